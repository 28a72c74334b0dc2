"""GML map loader: the RCRS sample map, a tiny hand-written map, and one test per error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rescue_des.city.gml import load_gml, looks_like_degrees
from rescue_des.city.model import City
from rescue_des.errors import MapFormatError
from tests.conftest import SAMPLE_MAPS

SAMPLE = SAMPLE_MAPS / "test-gml"

HEADER = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<rcr:map xmlns:rcr="urn:roborescue:map:gml" xmlns:xlink="http://www.w3.org/1999/xlink" '
    'xmlns:gml="http://www.opengis.net/gml">\n'
)
SCENARIO_HEADER = (
    '<?xml version="1.0" encoding="UTF-8"?>\n<scenario:scenario xmlns:scenario="urn:roborescue:map:scenario">\n'
)


# --------------------------------------------------------------------------- helpers


def components(city: City) -> int:
    parent = list(range(city.n_nodes))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for h, t in zip(city.road_head, city.road_tail, strict=True):
        parent[find(int(h))] = find(int(t))
    return len({find(i) for i in range(city.n_nodes)})


def make_gml(
    nodes: dict[str, str],
    areas: list[tuple[str, str, list[tuple[str, str, str | None]], str]],
    extra_edges: str = "",
) -> str:
    """A map.gml text: ``areas`` are (kind, id, ring of (node a, node b, neighbour), Face attrs).

    Edges are made once per node pair; an area walking an edge backwards uses orientation "-".
    """
    edges: dict[tuple[str, str], str] = {}
    faces = {"road": [], "building": []}
    for kind, ident, ring, attrs in areas:
        lines = []
        for a, b, nb in ring:
            if (a, b) in edges:
                eid, orient = edges[(a, b)], "+"
            elif (b, a) in edges:
                eid, orient = edges[(b, a)], "-"
            else:
                eid, orient = f"{100 + len(edges)}", "+"
                edges[(a, b)] = eid
            nb_attr = f' rcr:neighbour="{nb}"' if nb else ""
            lines.append(f'<gml:directedEdge orientation="{orient}" xlink:href="#{eid}"{nb_attr}/>')
        faces[kind].append(
            f'<rcr:{kind} gml:id="{ident}"><gml:Face {attrs}>' + "".join(lines) + f"</gml:Face></rcr:{kind}>"
        )
    node_xml = "".join(
        f'<gml:Node gml:id="{i}"><gml:pointProperty><gml:Point><gml:coordinates>{xy}</gml:coordinates>'
        "</gml:Point></gml:pointProperty></gml:Node>\n"
        for i, xy in nodes.items()
    )
    edge_xml = "".join(
        f'<gml:Edge gml:id="{eid}"><gml:directedNode orientation="-" xlink:href="#{a}"/>'
        f'<gml:directedNode orientation="+" xlink:href="#{b}"/></gml:Edge>\n'
        for (a, b), eid in edges.items()
    )
    return (
        HEADER
        + f"<rcr:nodelist>\n{node_xml}</rcr:nodelist>\n"
        + f"<rcr:edgelist>\n{edge_xml}{extra_edges}</rcr:edgelist>\n"
        + "<rcr:buildinglist>\n"
        + "\n".join(faces["building"])
        + "\n</rcr:buildinglist>\n<rcr:roadlist>\n"
        + "\n".join(faces["road"])
        + "\n</rcr:roadlist>\n<rcr:spacelist/>\n</rcr:map>\n"
    )


# Two road areas side by side (A: 0..10 x 0..10, B: 10..30 x 0..10), building 50 on top of A with a
# door into A, building 51 on top of 50 whose only door is into 50, building 52 alone near B.
TINY_NODES = {
    "0": "0,0",
    "1": "10,0",
    "2": "30,0",
    "3": "30,10",
    "4": "10,10",
    "5": "0,10",
    "6": "0,20",
    "7": "10,20",
    "8": "0,30",
    "9": "10,30",
    "10": "25,20",
    "11": "30,20",
    "12": "30,25",
    "13": "25,25",
}
TINY_AREAS = [
    ("road", "20", [("0", "1", None), ("1", "4", "21"), ("4", "5", "50"), ("5", "0", None)], ""),
    ("road", "21", [("1", "2", None), ("2", "3", None), ("3", "4", None), ("4", "1", "20")], ""),
    (
        "building",
        "50",
        [("5", "4", "20"), ("4", "7", None), ("7", "6", "51"), ("6", "5", None)],
        'rcr:floors="3" rcr:buildingcode="5" rcr:importance="1"',
    ),
    ("building", "51", [("6", "7", "50"), ("7", "9", None), ("9", "8", None), ("8", "6", None)], ""),
    (
        "building",
        "52",
        [("10", "11", None), ("11", "12", None), ("12", "13", None), ("13", "10", None)],
        'rcr:floors="2" rcr:buildingcode="1"',
    ),
]
TINY_SCENARIO = (
    SCENARIO_HEADER
    + """  <scenario:refuge scenario:location="50" scenario:bedCapacity="4"/>
  <scenario:firestation scenario:location="52"/>
  <scenario:civilian scenario:location="50"/>
  <scenario:civilian scenario:location="21"/>
  <scenario:civilian scenario:location="20"/>
  <scenario:firebrigade scenario:location="21"/>
  <scenario:policeforce scenario:location="51"/>
  <scenario:ambulanceteam scenario:location="20"/>
  <scenario:hydrant scenario:location="21"/>
  <scenario:gasstation scenario:location="52"/>
  <scenario:fire scenario:location="51"/>
  <scenario:aftershock scenario:time="30" scenario:intensity="0.7"/>
</scenario:scenario>
"""
)


def write_map(folder: Path, gml: str, scenario: str | None = TINY_SCENARIO) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "map.gml").write_text(gml, encoding="utf-8")
    if scenario is not None:
        (folder / "scenario.xml").write_text(scenario, encoding="utf-8")
    return folder


def scenario_with(*lines: str) -> str:
    return SCENARIO_HEADER + "".join(f"  {line}\n" for line in lines) + "</scenario:scenario>\n"


def load_error(folder: Path) -> str:
    with pytest.raises(MapFormatError) as info:
        load_gml(folder)
    return str(info.value)


# --------------------------------------------------------------------------- sample map


@pytest.fixture(scope="module")
def sample() -> City:
    if not (SAMPLE / "map.gml").exists():
        pytest.skip(f"{SAMPLE} not found (no sample maps on the map search path)")
    return load_gml(SAMPLE)


def test_sample_counts(sample: City) -> None:
    assert sample.n_buildings == 37
    assert sample.n_nodes == 58
    assert len(sample.node_ids) == 58
    assert len(sample.population.civilians) == 5
    assert len(sample.population.fire_brigades) == 1
    assert len(sample.population.police_forces) == 1
    assert len(sample.population.ambulance_teams) == 1
    assert len(sample.refuges) == 2
    assert sorted(sample.refuge_beds.tolist()) == [2, 3]
    assert {int(sample.building_ids[r]) for r in sample.refuges} == {255, 298}


def test_sample_roads(sample: City) -> None:
    assert sample.n_roads > 0
    assert np.all(sample.road_width > 0)
    assert np.all(sample.road_length > 0)
    assert np.all(sample.road_head != sample.road_tail)
    pairs = {tuple(sorted(p)) for p in zip(sample.road_head.tolist(), sample.road_tail.tolist(), strict=True)}
    assert len(pairs) == sample.n_roads  # one road per unordered pair of areas
    # A road goes from a centroid to the shared edge and on: never shorter than the straight line.
    straight = np.linalg.norm(sample.node_xy[sample.road_head] - sample.node_xy[sample.road_tail], axis=1)
    assert np.all(sample.road_length >= straight - 1e-9)
    assert components(sample) == 1, f"road graph has {components(sample)} components"


def test_sample_buildings_and_agents(sample: City) -> None:
    assert np.all((sample.building_entrance >= 0) & (sample.building_entrance < sample.n_nodes))
    assert np.all(sample.building_ground_area > 0)
    assert np.all(sample.building_floors >= 1)
    assert set(sample.building_material.tolist()) <= {0, 1, 2}
    pop = sample.population
    for group in (pop.fire_brigades, pop.police_forces, pop.ambulance_teams):
        assert group.dtype == np.int64
        assert np.all((group >= 0) & (group < sample.n_nodes))
    assert np.all((pop.civilians >= 0) & (pop.civilians < sample.n_buildings))
    # Named starts of the sample: civilians in building 254, agents on road areas 256, 279, 976.
    assert set(sample.building_ids[pop.civilians].tolist()) == {254}
    assert int(sample.node_ids[pop.fire_brigades[0]]) == 256
    assert int(sample.node_ids[pop.police_forces[0]]) == 279
    assert int(sample.node_ids[pop.ambulance_teams[0]]) == 976


# --------------------------------------------------------------------------- tiny map


def test_tiny_map(tmp_path: Path) -> None:
    city = load_gml(write_map(tmp_path / "tiny", make_gml(TINY_NODES, TINY_AREAS)))
    assert city.name == "tiny"
    assert city.node_ids.tolist() == [20, 21]
    assert city.building_ids.tolist() == [50, 51, 52]
    np.testing.assert_allclose(city.node_xy, [[5, 5], [20, 5]])
    assert city.road_head.tolist() == [0] and city.road_tail.tolist() == [1]
    np.testing.assert_allclose(city.road_length, [5 + 10])  # centroid -> edge midpoint (10, 5) -> centroid
    np.testing.assert_allclose(city.road_width, [10])
    assert city.road_ids.tolist() == [0]

    np.testing.assert_allclose(city.building_xy, [[5, 15], [5, 25], [27.5, 22.5]])
    np.testing.assert_allclose(city.building_footprint[0], [[0, 10], [10, 10], [10, 20], [0, 20]])
    np.testing.assert_allclose(city.building_ground_area, [100, 100, 25])
    assert city.building_floors.tolist() == [3, 1, 2]  # 51 has no rcr:floors: default 1
    assert city.building_material.tolist() == [2, 0, 1]  # code 5 clipped to 2; default 0
    # 50 opens into road area 20; 51 reaches it through 50; 52 has no door: nearest node (21).
    assert city.building_entrance.tolist() == [0, 0, 1]

    assert city.refuges.tolist() == [0] and city.refuge_beds.tolist() == [4]
    assert city.fire_stations.tolist() == [2]
    assert city.hydrants.tolist() == [0]
    pop = city.population
    # civilian on 50 stays; on road 21 -> building entering 21 (52); on road 20 -> first entering 20 (50)
    assert pop.civilians.tolist() == [0, 2, 0]
    assert pop.fire_brigades.tolist() == [1]
    assert pop.police_forces.tolist() == [0]  # building 51's entrance
    assert pop.ambulance_teams.tolist() == [0]
    assert pop.fire_points.tolist() == [1]
    assert city.aftershocks == ((30, 0.7),)
    for arr in (city.road_head, city.building_entrance, city.refuges, city.hydrants, pop.civilians):
        assert arr.dtype == np.int64


def test_no_scenario_means_empty_population(tmp_path: Path) -> None:
    city = load_gml(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scenario=None))
    assert len(city.population.civilians) == 0
    assert len(city.population.fire_points) == 0
    assert len(city.refuges) == 0 and len(city.refuge_beds) == 0
    assert city.n_buildings == 3


def test_refuge_without_beds_is_unlimited(tmp_path: Path) -> None:
    scen = scenario_with('<scenario:refuge scenario:location="52"/>')
    city = load_gml(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scen))
    assert city.refuges.tolist() == [2] and city.refuge_beds.tolist() == [-1]


def test_string_ids_are_kept(tmp_path: Path) -> None:
    areas = [(k, f"a{i}", ring, attrs) for k, i, ring, attrs in TINY_AREAS]
    areas = [(k, i, [(a, b, f"a{nb}" if nb else None) for a, b, nb in ring], at) for k, i, ring, at in areas]
    city = load_gml(write_map(tmp_path / "m", make_gml(TINY_NODES, areas), scenario=None))
    assert city.node_ids.tolist() == ["a20", "a21"]
    assert city.building_ids.tolist() == ["a50", "a51", "a52"]


# --------------------------------------------------------------------------- errors


def test_missing_folder_and_file(tmp_path: Path) -> None:
    assert "not found" in load_error(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    msg = load_error(tmp_path / "empty")
    assert "map.gml" in msg and "not found" in msg


def test_malformed_xml(tmp_path: Path) -> None:
    text = make_gml(TINY_NODES, TINY_AREAS).replace("</rcr:nodelist>", "</rcr:nodelis>", 1)
    msg = load_error(write_map(tmp_path / "m", text))
    assert "map.gml" in msg and "malformed XML" in msg
    line = text.splitlines().index("</rcr:nodelis>") + 1
    assert f"line {line}, column 2" in msg


def test_malformed_scenario(tmp_path: Path) -> None:
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), TINY_SCENARIO[:-30]))
    assert "scenario.xml" in msg and "malformed XML" in msg and "line" in msg


def test_dangling_edge_reference(tmp_path: Path) -> None:
    text = make_gml(TINY_NODES, TINY_AREAS).replace('xlink:href="#100"/>', 'xlink:href="#999"/>', 1)
    msg = load_error(write_map(tmp_path / "m", text))
    assert "map.gml" in msg and "edge 999" in msg and "road 20" in msg


def test_dangling_node_reference(tmp_path: Path) -> None:
    bad = '<gml:Edge gml:id="900"><gml:directedNode xlink:href="#0"/><gml:directedNode xlink:href="#77"/></gml:Edge>'
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS, extra_edges=bad)))
    assert "map.gml" in msg and "edge 900" in msg and "node 77" in msg


def test_dangling_neighbour(tmp_path: Path) -> None:
    areas = list(TINY_AREAS)
    areas[4] = ("building", "52", [("10", "11", "404"), *TINY_AREAS[4][2][1:]], "")
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, areas)))
    assert "map.gml" in msg and "404" in msg and "building 52" in msg


def test_bad_coordinate(tmp_path: Path) -> None:
    nodes = dict(TINY_NODES)
    nodes["7"] = "10,abc"
    msg = load_error(write_map(tmp_path / "m", make_gml(nodes, TINY_AREAS)))
    assert "map.gml" in msg and "node 7" in msg and "10,abc" in msg


@pytest.mark.parametrize("xy", ["1e308,43.160", "10,-1e160", "1e10,0"])
def test_a_coordinate_beyond_any_city_is_an_error(tmp_path: Path, xy: str) -> None:
    """Huge but finite coordinates overflowed the areas (a segfault in numpy) or the partition."""
    nodes = dict(TINY_NODES)
    nodes["7"] = xy
    msg = load_error(write_map(tmp_path / "m", make_gml(nodes, TINY_AREAS)))
    assert "map.gml" in msg and "node 7" in msg and "out of range" in msg


SPHERE_M_PER_DEGREE = 6_371_008.8 * math.pi / 180  # the mean Earth sphere: independent of the loader's WGS84 series


@pytest.mark.parametrize("lon0, lat0", [(-1.39, 50.94), (135.19, 34.69), (-43.2, -22.9)])
def test_a_map_in_longitude_latitude_degrees_loads_in_metres(tmp_path: Path, lon0: float, lat0: float) -> None:
    """Older RCRS maps of this format (Southampton) give "lon,lat" degrees: the tiny map written
    so (through a spherical Earth) loads as the same map in metres, within the 0.5 % between the
    sphere and the ellipsoid, corner at the origin."""
    metres = load_gml(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS)))
    per_lat = SPHERE_M_PER_DEGREE
    per_lon = SPHERE_M_PER_DEGREE * math.cos(math.radians(lat0))
    nodes = {}
    for ident, xy in TINY_NODES.items():
        x, y = (float(v) for v in xy.split(","))
        nodes[ident] = f"{lon0 + x / per_lon!r},{lat0 + y / per_lat!r}"
    degrees = load_gml(write_map(tmp_path / "d", make_gml(nodes, TINY_AREAS)))
    np.testing.assert_allclose(degrees.node_xy, metres.node_xy, rtol=5e-3, atol=1e-6)
    np.testing.assert_allclose(degrees.road_length, metres.road_length, rtol=5e-3)
    np.testing.assert_allclose(degrees.road_width, metres.road_width, rtol=5e-3)
    np.testing.assert_allclose(degrees.building_ground_area, metres.building_ground_area, rtol=1e-2)
    assert degrees.building_entrance.tolist() == metres.building_entrance.tolist()


def test_only_degree_sized_maps_are_read_as_degrees() -> None:
    assert looks_like_degrees([(-1.3900, 50.9446), (-1.3772, 50.9312)])
    assert not looks_like_degrees([(0.0, 0.0), (30.0, 30.0)])  # the tiny map: 30 m across
    assert not looks_like_degrees([(-3.16, -3.16), (83.16, 43.16)])  # RCRS's test map, in metres
    assert not looks_like_degrees([(500_000.0, 4_000_000.0), (500_400.0, 4_000_300.0)])  # UTM metres
    assert not looks_like_degrees([(200.0, 50.0), (200.5, 50.5)])  # beyond ±180: not a longitude
    assert not looks_like_degrees([(1.0, 2.0)])  # one node spans nothing


def test_the_meijo_format_is_named_in_its_error(tmp_path: Path) -> None:
    meijo = (
        '<?xml version="1.0" encoding="UTF-8"?>\n<Topology xmlns="http://www.opengis.net/app" '
        'xmlns:rcrs="http://sakura.meijo-u.ac.jp/rcrs"><rcrs:Version>RCRSGML[1]</rcrs:Version></Topology>\n'
    )
    msg = load_error(write_map(tmp_path / "m", meijo))
    assert "map.gml" in msg and "expected rcr:map" in msg and "Meijo" in msg


def test_aftershocks_of_the_scenario_file_are_read(tmp_path: Path) -> None:
    """RCRS's scenario.xml has had ``aftershock`` elements (time, intensity; no location) since 2013."""
    scenario = scenario_with(
        '<scenario:aftershock scenario:time="40" scenario:intensity="0.5"/>',
        '<scenario:civilian scenario:location="50"/>',
        '<scenario:aftershock scenario:time="20" scenario:intensity="1.2"/>',
    )
    city = load_gml(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scenario))
    assert city.aftershocks == ((20, 1.2), (40, 0.5))
    assert city.population.civilians.tolist() == [0]
    none = scenario_with('<scenario:civilian scenario:location="50"/>')
    assert load_gml(write_map(tmp_path / "none", make_gml(TINY_NODES, TINY_AREAS), none)).aftershocks == ()
    assert load_gml(write_map(tmp_path / "no-file", make_gml(TINY_NODES, TINY_AREAS), None)).aftershocks == ()


@pytest.mark.parametrize(
    "attrs, expected",
    [
        ('scenario:time="1" scenario:intensity="0.5"', "time expects a cycle from 2"),
        ('scenario:time="ten" scenario:intensity="0.5"', "got 'ten'"),
        ('scenario:intensity="0.5"', "got None"),
        ('scenario:time="30" scenario:intensity="-1"', "intensity expects a number from 0"),
        ('scenario:time="30" scenario:intensity="nan"', "got 'nan'"),
        ('scenario:time="30"', "intensity expects"),
    ],
)
def test_a_bad_aftershock_is_an_error_naming_its_line(tmp_path: Path, attrs: str, expected: str) -> None:
    scenario = scenario_with(f"<scenario:aftershock {attrs}/>")
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scenario))
    assert "scenario.xml" in msg and "line 3" in msg and expected in msg


def test_a_negative_building_code_is_concrete_as_in_rcrs(tmp_path: Path) -> None:
    areas = [a if a[1] != "52" else (*a[:3], 'rcr:floors="2" rcr:buildingcode="-1"') for a in TINY_AREAS]
    assert load_gml(write_map(tmp_path / "m", make_gml(TINY_NODES, areas))).building_material.tolist() == [2, 0, 2]


def test_unknown_scenario_location(tmp_path: Path) -> None:
    scen = scenario_with(
        '<scenario:civilian scenario:location="50"/>', '<scenario:civilian scenario:location="12345"/>'
    )
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scen))
    assert "scenario.xml" in msg and "civilian" in msg and "12345" in msg and "line 4" in msg


def test_unknown_scenario_element(tmp_path: Path) -> None:
    scen = scenario_with('<scenario:tsunami scenario:location="20"/>')
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scen))
    assert "scenario.xml" in msg and "tsunami" in msg


def test_wrong_kind_of_location(tmp_path: Path) -> None:
    scen = scenario_with('<scenario:refuge scenario:location="20"/>')
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scen))
    assert "scenario.xml" in msg and "refuge" in msg and "20" in msg and "road area" in msg
    scen = scenario_with('<scenario:hydrant scenario:location="50"/>')
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scen))
    assert "hydrant" in msg and "50" in msg


def test_bad_bed_capacity_and_floors(tmp_path: Path) -> None:
    scen = scenario_with('<scenario:refuge scenario:location="50" scenario:bedCapacity="many"/>')
    msg = load_error(write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scen))
    assert "scenario.xml" in msg and "bedCapacity" in msg and "many" in msg
    areas = list(TINY_AREAS)
    areas[3] = ("building", "51", TINY_AREAS[3][2], 'rcr:floors="two"')
    msg = load_error(write_map(tmp_path / "n", make_gml(TINY_NODES, areas), scenario=None))
    assert "map.gml" in msg and "building 51" in msg and "floors" in msg
