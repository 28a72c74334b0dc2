"""The city as a networkx graph: counts, lengths and attributes come back as the city has them."""

from __future__ import annotations

from dataclasses import replace

import networkx as nx
import numpy as np
import pytest
from conftest import SAMPLE_MAPS

from rescue_des import load_scenario
from rescue_des.city.graph_export import to_networkx
from rescue_des.city.load import load_city, load_map_dir
from rescue_des.city.prepared import prepare_city
from rescue_des.engine import Simulation


def assert_round_trip(g: nx.MultiGraph, city, paths, block: np.ndarray) -> None:
    """Every node and road once, with the city's positions, lengths, widths, paths and ``block``."""
    assert g.number_of_nodes() == city.n_nodes
    assert g.number_of_edges() == city.n_roads
    edges = sorted(g.edges(keys=True, data=True), key=lambda e: e[2])
    assert [e[2] for e in edges] == list(range(city.n_roads))  # keyed by road index
    assert sum(d["length"] for *_, d in edges) == pytest.approx(city.road_length.sum())
    for name, values in (
        ("length", city.road_length),
        ("width", city.road_width),
        ("block", block),
        ("path", paths.road_path),
    ):
        assert np.array_equal([d[name] for *_, d in edges], values), name
    ends = np.array([sorted((a, b)) for a, b, *_ in edges])
    assert np.array_equal(ends, np.sort(np.column_stack([city.road_head, city.road_tail]), axis=1))
    xy = np.array([(g.nodes[n]["x"], g.nodes[n]["y"]) for n in range(city.n_nodes)])
    assert np.array_equal(xy, city.node_xy)


def test_default_city_round_trip():
    prepared = prepare_city(load_city(load_scenario(None)), free_police=2, seed=0)
    g = prepared.to_networkx()
    assert g.graph["name"] == prepared.city.name
    assert_round_trip(g, prepared.city, prepared.paths, np.zeros(prepared.city.n_roads))


@pytest.mark.parametrize("name", ["kobe-legacy", "vc-legacy", "test-gml"])
def test_sample_map_round_trip(name):
    folder = SAMPLE_MAPS / name
    if not folder.is_dir():
        pytest.skip(f"{folder} not found (no sample maps on the map search path)")
    city = load_map_dir(folder)
    prepared = prepare_city(city, free_police=0, seed=0)
    own = city.initial_block_width if city.initial_block_width is not None else np.zeros(city.n_roads)
    assert_round_trip(city.to_networkx(), city, prepared.paths, own)  # the city's paths are the prepared ones


def test_parallel_roads_are_kept(tiny_city):
    """Two roads between the same nodes stay two edges (a Graph would keep one)."""
    c = tiny_city
    city = replace(
        c,
        road_head=np.append(c.road_head, c.road_head[0]),
        road_tail=np.append(c.road_tail, c.road_tail[0]),
        road_length=np.append(c.road_length, 2 * c.road_length[0]),
        road_width=np.append(c.road_width, 4.0),
        initial_block_width=np.append(c.initial_block_width, 0.0),
    )
    g = to_networkx(city)
    a, b = int(c.road_head[0]), int(c.road_tail[0])
    assert g.number_of_edges(a, b) == 2
    assert g.edges[a, b, c.n_roads]["length"] == 2 * c.road_length[0]
    assert_round_trip(g, city, prepare_city(city, free_police=0, seed=0).paths, city.initial_block_width)


def test_simulation_has_the_blockades_of_now():
    sim = Simulation(load_scenario(None), seed=1, cycles=20)
    sim.run()
    g = sim.to_networkx()
    assert_round_trip(g, sim.prepared.city, sim.prepared.paths, sim.world.roads.block)
    blocked = [(a, b) for a, b, d in g.edges(data=True) if d["block"] > 0]
    assert 0 < len(blocked) < g.number_of_edges()  # the earthquake blocked some roads, not all


def test_block_of_the_wrong_shape_is_refused(tiny_city):
    with pytest.raises(ValueError, match=r"one width per road, \(14,\)"):
        to_networkx(tiny_city, block=np.zeros(3))


def test_the_documented_networkx_example_prints_what_the_page_says():
    """The Getting started page's snippet, run as it is written; its comment gives the figure it prints."""
    import contextlib
    import io
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "getting-started.md").read_text(encoding="utf-8")
    section = page[page.index("### The city as a networkx graph") :]
    code = section[section.index("```python") + len("```python") : section.index("```", section.index("```python") + 9)]
    claimed = re.search(r"#\s*(\d+)\s*$", code.strip()).group(1)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "getting-started.md", "exec"), {})
    assert out.getvalue().split()[0] == claimed, out.getvalue()


def test_legacy_edges_carry_their_lanes(tiny_city):
    assert "lanes_to_head" not in next(iter(to_networkx(tiny_city).edges(data=True)))[2]
    lanes = np.tile([2, 1], (tiny_city.n_roads, 1))
    g = to_networkx(replace(tiny_city, road_lanes=lanes))
    assert all(d["lanes_to_head"] == 2 and d["lanes_to_tail"] == 1 for _, _, d in g.edges(data=True))
