"""Legacy binary maps: the Kobe sample's figures, a round trip that never skips, and every bad input."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_des.city.legacy import blockades_order, load_legacy
from rescue_des.city.legacy_writer import write_legacy
from rescue_des.city.paths import build_paths
from rescue_des.errors import MapFormatError
from tests.conftest import make_tiny_city


def test_kobe_figures(kobe_dir):
    city = load_legacy(kobe_dir)
    assert (city.n_nodes, city.n_roads, city.n_buildings) == (765, 820, 740)
    assert build_paths(city.n_nodes, city.road_head, city.road_tail).n_paths == 208
    pop = city.population
    counts = tuple(len(a) for a in (pop.civilians, pop.fire_brigades, pop.police_forces, pop.ambulance_teams))
    assert counts == (79, 8, 7, 7)
    assert len(city.refuges) == 5 and len(pop.fire_points) == 3
    assert np.all(city.initial_block_width <= city.road_width)


def test_kobe_blockades_in_road_bin_order_would_exceed_widths(kobe_dir):
    """The reason for the sorted order: read naively, blocks are wider than their roads."""
    raw = np.loadtxt(kobe_dir / "blockades.lst") / 1000.0
    city = load_legacy(kobe_dir)
    assert np.count_nonzero(raw > city.road_width + 1e-9) > 0
    assert np.count_nonzero(city.initial_block_width > city.road_width + 1e-9) == 0


def test_round_trip(tmp_path):
    city = make_tiny_city()
    write_legacy(city, tmp_path)
    back = load_legacy(tmp_path)
    assert np.allclose(back.node_xy, city.node_xy, atol=1e-3)
    assert np.array_equal(back.road_head, city.road_head) and np.array_equal(back.road_tail, city.road_tail)
    assert np.allclose(back.road_length, city.road_length, atol=1e-3)
    assert np.allclose(back.road_width, city.road_width)
    assert np.allclose(back.initial_block_width, city.initial_block_width)
    assert np.array_equal(back.building_entrance, city.building_entrance)
    assert np.array_equal(back.building_material, city.building_material)
    assert np.allclose(back.building_ground_area, city.building_ground_area)
    for a, b in zip(back.population.__dict__.values(), city.population.__dict__.values(), strict=True):
        assert np.array_equal(np.sort(a), np.sort(b))
    assert np.array_equal(back.refuges, city.refuges)


def test_blockades_order_is_by_integer_midpoint_then_file_order():
    order = blockades_order(np.array([10, 0, 5, 3]), np.array([0, 0, 5, 4]))
    # midpoints 5, 0, 5, 3 → road 1, road 3, then roads 0 and 2 tied at 5 in file order
    assert order.tolist() == [1, 3, 0, 2]


@pytest.fixture
def written(tmp_path):
    write_legacy(make_tiny_city(), tmp_path)
    return tmp_path


def _error(folder) -> str:
    with pytest.raises(MapFormatError) as info:
        load_legacy(folder)
    return str(info.value)


def test_missing_file(written):
    (written / "road.bin").unlink()
    msg = _error(written)
    assert "road.bin" in msg and "not found" in msg


def test_truncated_bin(written):
    data = (written / "building.bin").read_bytes()
    (written / "building.bin").write_bytes(data[:-8])
    msg = _error(written)
    assert "building.bin" in msg and "byte offset" in msg and "truncated" in msg


def test_padded_bin(written):
    with open(written / "node.bin", "ab") as f:
        f.write(b"\0" * 8)
    msg = _error(written)
    assert "node.bin" in msg and "left after the last record" in msg


def test_odd_size_bin(written):
    with open(written / "road.bin", "ab") as f:
        f.write(b"\0")
    assert "multiple of 4" in _error(written)


def test_record_count_larger_than_file(written):
    data = bytearray((written / "road.bin").read_bytes())
    data[12:16] = np.int32(10_000).tobytes()
    (written / "road.bin").write_bytes(bytes(data))
    msg = _error(written)
    assert "road.bin" in msg and "byte offset 12" in msg and "record count 10000" in msg


def test_negative_count(written):
    data = bytearray((written / "node.bin").read_bytes())
    data[12:16] = np.int32(-3).tobytes()
    (written / "node.bin").write_bytes(bytes(data))
    assert "negative record count" in _error(written)


def test_gisini_unknown_id(written):
    with open(written / "gisini.txt", "a") as f:
        f.write("Civilian=424242\n")
    msg = _error(written)
    assert "gisini.txt" in msg and "424242" in msg and "line" in msg


def test_gisini_non_integer(written):
    with open(written / "gisini.txt", "a") as f:
        f.write("Refuge=abc\n")
    assert "expects an integer" in _error(written)


def _old_layout(new_text: str) -> str:
    """The same objects in the older gisini layout (sections, KindNum counts, Kind<i>=0,0,id,…)."""
    by_kind: dict[str, list[str]] = {}
    for line in new_text.splitlines():
        if "=" in line and not line.startswith("#"):
            kind, _, ident = line.partition("=")
            by_kind.setdefault(kind.strip(), []).append(ident.strip())
    out = ["[MotionLessObject]"]
    for kind, idents in by_kind.items():
        out.append(f"{kind}Num={len(idents)}")
        out += [f"{kind}{i}=0,0,{ident},0,0,0,0" for i, ident in enumerate(idents)]
    return "\n".join(out) + "\n"


def test_gisini_older_layout_gives_the_same_population(written):
    before = load_legacy(written).population
    gis = written / "gisini.txt"
    gis.write_text(_old_layout(gis.read_text()))
    after = load_legacy(written).population
    for kind in ("civilians", "fire_brigades", "police_forces", "ambulance_teams", "fire_points"):
        assert np.array_equal(getattr(before, kind), getattr(after, kind)), kind
    assert len(before.civilians) and len(before.fire_brigades)


def test_gisini_as_rcrs_mapfiles_writes_it(written):
    """Moving objects on a road carry the metres along it; important buildings have lines of
    their own (RCRS's MapFiles.writeGISMovingObjects / writeGISImportantBuildings)."""
    city = load_legacy(written)
    gis = written / "gisini.txt"
    text = gis.read_text()
    road = int(city.road_ids[0])
    building = int(city.building_ids[0])
    gis.write_text(text + f"FireBrigade={road},12\n# Important buildings\nImportantBuilding {building}=3\n")
    after = load_legacy(written).population
    assert len(after.fire_brigades) == len(city.population.fire_brigades) + 1
    assert after.fire_brigades[-1] == city.road_head[0]
    assert np.array_equal(after.civilians, city.population.civilians)


def test_gisini_older_layout_counts_must_add_up(written):
    gis = written / "gisini.txt"
    text = _old_layout(gis.read_text())
    gis.write_text(text.replace("CivilianNum=", "CivilianNum=9"))
    assert "CivilianNum=9" in _error(written) and "lists" in _error(written)


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        (lambda t: t.replace("FireBrigade=", "FireBrigde="), "unknown key 'FireBrigde'"),
        (lambda t: t + "\x00\x01garbage\n", "expected Kind=id"),
        (lambda t: "", "lists no object"),
        (lambda t: "# only a comment\n", "lists no object"),
    ],
)
def test_gisini_typos_and_garbage_are_errors_not_missing_agents(written, damage, needle):
    gis = written / "gisini.txt"
    gis.write_text(damage(gis.read_text()), encoding="latin-1")
    msg = _error(written)
    assert "gisini.txt" in msg and needle in msg


def _building_starts(ints: np.ndarray) -> list[int]:
    """Int index of each building record's id in building.bin (after its size word)."""
    starts, at = [], 4  # 3 header ints and the count
    for _ in range(int(ints[3])):
        starts.append(at + 1)
        n_ent = int(ints[at + 9])
        n_apex = int(ints[at + 10 + n_ent + 4])
        at += 10 + n_ent + 5 + 2 * n_apex
    return starts


def _edit_ints(path, edit) -> None:
    ints = np.frombuffer(path.read_bytes(), "<i4").copy()
    edit(ints)
    path.write_bytes(ints.tobytes())


@pytest.mark.parametrize("width", [0, -5000])
def test_a_road_without_width_is_an_error(written, width):
    _edit_ints(written / "road.bin", lambda ints: ints.__setitem__(14, width))  # the first road's width
    msg = _error(written)
    assert "road.bin" in msg and "byte offset 56" in msg and f"width {width} mm" in msg


def test_lanes_come_from_road_bin_and_negative_lanes_are_an_error(written):
    assert load_legacy(written).road_lanes.tolist()[0] == [1, 1]  # the writer's one lane each way
    _edit_ints(written / "road.bin", lambda ints: ints.__setitem__(19, 3))  # the first road's linesToTail
    assert load_legacy(written).road_lanes.tolist()[0] == [1, 3]
    _edit_ints(written / "road.bin", lambda ints: ints.__setitem__(18, -1))  # its linesToHead
    msg = _error(written)
    assert "road.bin" in msg and "byte offset 72" in msg and "-1 lanes toward head" in msg


def test_a_building_without_apexes_and_a_twice_given_id_are_errors(written):
    path = written / "building.bin"
    original = path.read_bytes()
    ints = np.frombuffer(original, "<i4")
    first, second = _building_starts(ints)[:2]
    _edit_ints(path, lambda a: a.__setitem__(second, a[first]))
    assert "building.bin" in _error(written) and f"building id {ints[first]} is given twice" in _error(written)
    path.write_bytes(original)
    n_ent = int(ints[first + 8])
    apex_at = first + 8 + 1 + n_ent + 4  # after the entrances, three ints and the code
    kept = np.concatenate([ints[: apex_at + 1], ints[apex_at + 1 + 2 * int(ints[apex_at]) :]]).astype("<i4")
    kept[apex_at] = 0
    path.write_bytes(kept.tobytes())
    msg = _error(written)
    assert "building.bin" in msg and f"byte offset {4 * apex_at}" in msg and "0 apexes" in msg


def test_road_refers_to_missing_node(written):
    data = bytearray((written / "road.bin").read_bytes())
    data[24:28] = np.int32(999_999).tobytes()  # head of the first road
    (written / "road.bin").write_bytes(bytes(data))
    msg = _error(written)
    assert "road.bin" in msg and "999999" in msg


def test_block_wider_than_road(written):
    lines = (written / "blockades.lst").read_text().split()
    lines[0] = "99999"
    (written / "blockades.lst").write_text("\n".join(lines) + "\n")
    msg = _error(written)
    assert "blockades.lst" in msg and "exceed" in msg


def test_blockades_wrong_count(written):
    (written / "blockades.lst").write_text("0\n0\n")
    assert "expected one per road" in _error(written)


# ---- what RCRS's own readers accept (its GIS and blockade simulator, 2006) ------------------


def _gisini_lines(folder) -> list[str]:
    return (folder / "gisini.txt").read_text(encoding="latin-1").splitlines()


def test_a_civilian_on_a_node_or_a_road_goes_into_a_building(written):
    """RCRS's GIS places civilians on nodes and roads too; ours live in buildings: the first
    whose entrance is that node (a road: its head), else the nearest, as a GML civilian on a road."""
    city = make_tiny_city()
    ids = write_legacy(city, written)
    entrance = int(city.building_entrance[0])
    road = int(np.flatnonzero(city.road_head == entrance)[0])
    lines = [ln for ln in _gisini_lines(written) if not ln.startswith("Civilian=")]
    lines += [f"Civilian={ids['node_ids'][entrance]}", f"Civilian={ids['road_ids'][road]}"]
    (written / "gisini.txt").write_text("\n".join(lines) + "\n", encoding="latin-1")
    back = load_legacy(written)
    first = int(np.flatnonzero(city.building_entrance == entrance)[0])
    assert back.population.civilians.tolist() == [first, first]


def test_blockades_lst_may_carry_comment_lines(written):
    before = load_legacy(written).initial_block_width
    text = (written / "blockades.lst").read_text()
    (written / "blockades.lst").write_text("# written by hand\n" + text.replace("\n", "\n# note\n", 1))
    np.testing.assert_array_equal(load_legacy(written).initial_block_width, before)


def test_without_blockades_lst_the_block_of_road_bin_is_the_start(written):
    (written / "blockades.lst").unlink()
    assert load_legacy(written).initial_block_width is None  # every block 0 in road.bin: none given
    _edit_ints(written / "road.bin", lambda ints: ints.__setitem__(15, 1500))  # the first road's block, mm
    back = load_legacy(written)
    assert back.initial_block_width[0] == pytest.approx(1.5) and not back.initial_block_width[1:].any()
    _edit_ints(written / "road.bin", lambda ints: ints.__setitem__(15, 10**8))
    msg = _error(written)
    assert "road.bin" in msg and "exceed" in msg
    _edit_ints(written / "road.bin", lambda ints: ints.__setitem__(15, -1))
    msg = _error(written)
    assert "road.bin" in msg and "block -1 mm" in msg


def test_an_id_in_two_files_is_an_error(written):
    ints = np.frombuffer((written / "road.bin").read_bytes(), "<i4")
    node_id = int(np.frombuffer((written / "node.bin").read_bytes(), "<i4")[5])
    assert int(ints[5]) != node_id
    _edit_ints(written / "road.bin", lambda a: a.__setitem__(5, node_id))  # the first road takes a node's id
    msg = _error(written)
    assert "road.bin" in msg and f"id {node_id} is in both node.bin and road.bin" in msg


def test_building_codes_beyond_steel_are_concrete_as_in_rcrs(written):
    starts = _building_starts(np.frombuffer((written / "building.bin").read_bytes(), "<i4"))

    def codes(ints):
        for k, at in enumerate(starts[:3]):
            n_ent = int(ints[at + 8])
            ints[at + 8 + 1 + n_ent + 3] = (-1, 7, 1)[k]

    _edit_ints(written / "building.bin", codes)
    assert load_legacy(written).building_material[:3].tolist() == [2, 2, 1]


def test_a_run_under_the_lanes_rule_opens_what_the_width_rule_keeps_shut(tmp_path):
    """The 3 m roads of the tiny city (one lane each way, 1.5 m) with a 1 m block: shut for the
    width rule (2 m free < 3 m), open for RCRS legacy traffic's (a third of a lane covered); the
    run, its start count and its MCAP cycle summary all follow the scenario's rule."""
    from dataclasses import replace

    from rescue_des import run
    from rescue_des.analysis.recording import load
    from rescue_des.engine import Simulation
    from rescue_des.scenario import parse_scenario

    city = make_tiny_city()
    block = np.where(city.road_width == 3.0, 1.0, 0.0)
    write_legacy(replace(city, initial_block_width=block), tmp_path / "m")
    narrow = int((block > 0).sum())
    assert narrow == 2
    starts = {}
    for rule in ("width", "lanes"):
        scen = parse_scenario(
            {
                "name": f"t-{rule}",
                "map": {"format": "legacy", "path": str(tmp_path / "m")},
                "disaster": {"intensity": 0.0, "passage": rule},
            }
        )
        sim = Simulation(scen, seed=1, cycles=2, responders="none")
        assert (sim.world.roads.lanes is None) == (rule == "width")
        mcap = tmp_path / f"{rule}.mcap"
        result = run(scen, seed=1, cycles=2, responders="none", mcap=mcap)
        starts[rule] = result.to_dict()["blocked_roads_start"]
        summaries = [r for r in load(mcap).events.to_pylist() if r.get("kind") == "CycleSummary"]
        assert summaries and all(s["impassable_roads"] == starts[rule] for s in summaries)
    assert starts == {"width": narrow, "lanes": 0}


def test_the_writer_keeps_a_maps_lanes(tmp_path):
    from dataclasses import replace

    city = make_tiny_city()
    lanes = np.tile([2, 2], (city.n_roads, 1))
    lanes[0] = (3, 0)  # a one-way road
    write_legacy(replace(city, road_lanes=lanes), tmp_path)
    assert load_legacy(tmp_path).road_lanes.tolist() == lanes.tolist()


def test_the_mcap_summary_follows_a_scripted_passage_width(tmp_path):
    """A script that sets ``disaster.passage_width`` changes the run's rule: the cycle summaries
    count impassable roads by the new width from then on, as the run does."""
    from dataclasses import replace

    from rescue_des import run
    from rescue_des.analysis.recording import load
    from rescue_des.scenario import parse_scenario

    city = make_tiny_city()
    write_legacy(replace(city, initial_block_width=np.where(city.road_width == 3.0, 1.0, 0.0)), tmp_path / "m")
    scen = parse_scenario(
        {
            "name": "t",
            "map": {"format": "legacy", "path": str(tmp_path / "m")},
            "disaster": {"intensity": 0.0},
            "script": [{"cycle": 3, "action": "set", "key": "disaster.passage_width", "value": 2.0}],
        }
    )
    run(scen, seed=1, cycles=6, responders="none", mcap=tmp_path / "t.mcap")
    summaries = [r for r in load(tmp_path / "t.mcap").events.to_pylist() if r.get("kind") == "CycleSummary"]
    by_cycle = {s["cycle"]: s["impassable_roads"] for s in summaries}
    assert by_cycle[1] == 2 and by_cycle[5] == 0  # 2 m free: shut at 3 m, open at 2 m
