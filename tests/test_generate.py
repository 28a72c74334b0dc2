"""The generated default city: size like Virtual City, sound geometry, determinism, scaling.

The geometric checks here are written independently of ``generate.py`` (plain loops over a
sample, no shared helpers) so that a bug in the generator's own clearance test cannot hide.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from rescue_des.city.generate import CityParams, generate_city
from rescue_des.city.model import City
from rescue_des.city.paths import build_paths, node_degree

DEFAULT = CityParams()


@pytest.fixture(scope="module")
def city() -> City:
    return generate_city(DEFAULT, seed=0)


# ----------------------------------------------------------------------------- geometry helpers


def _point_seg(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    L2 = float(ab @ ab)
    t = 0.0 if L2 == 0 else min(1.0, max(0.0, float((p - a) @ ab) / L2))
    return float(np.hypot(*(p - a - t * ab)))


def _segments_cross(p1, p2, q1, q2) -> bool:
    def orient(a, b, c) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    return d1 * d2 < 0 and d3 * d4 < 0


def _inside(p: np.ndarray, poly: np.ndarray) -> bool:
    x, y = p
    inside = False
    for k in range(len(poly)):
        (x1, y1), (x2, y2) = poly[k], poly[(k + 1) % len(poly)]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _seg_poly_distance(a: np.ndarray, b: np.ndarray, poly: np.ndarray) -> float:
    """Exact distance between a segment and a polygon (0 if they meet or it lies inside)."""
    if _inside(a, poly) or _inside(b, poly):
        return 0.0
    best = np.inf
    for k in range(len(poly)):
        e0, e1 = poly[k], poly[(k + 1) % len(poly)]
        if _segments_cross(a, b, e0, e1):
            return 0.0
        best = min(best, _point_seg(a, e0, e1), _point_seg(b, e0, e1), _point_seg(e0, a, b), _point_seg(e1, a, b))
    return best


# ----------------------------------------------------------------------------- size and counts


def test_default_size_like_virtual_city(city: City) -> None:
    assert abs(city.n_buildings - 1300) <= 0.15 * 1300
    assert abs(city.n_roads - 600) <= 0.25 * 600
    paths = build_paths(city.n_nodes, city.road_head, city.road_tail)
    assert abs(paths.n_paths - 400) <= 0.25 * 400
    assert paths.n_paths < city.n_roads  # some roads are chained through degree-2 nodes
    w, h = city.extent()
    assert 1200 <= max(w, h) <= 2200 and min(w, h) >= 900


def test_refuges_centres_and_population(city: City) -> None:
    assert len(city.refuges) == 4
    assert len(city.fire_stations) == len(city.police_offices) == len(city.ambulance_centres) == 1
    special = np.concatenate([city.refuges, city.fire_stations, city.police_offices, city.ambulance_centres])
    assert len(np.unique(special)) == len(special)
    pop = city.population
    assert (len(pop.civilians), len(pop.fire_brigades), len(pop.police_forces), len(pop.ambulance_teams)) == (
        70,
        10,
        10,
        8,
    )
    assert len(pop.fire_points) == 5
    assert not np.isin(pop.civilians, city.refuges).any()
    for nodes in (pop.fire_brigades, pop.police_forces, pop.ambulance_teams):
        assert nodes.min() >= 0 and nodes.max() < city.n_nodes
    assert not np.isin(pop.fire_points, special).any()
    assert city.refuge_beds is None and city.initial_block_width is None


def test_refuges_are_large_and_spread(city: City) -> None:
    area = city.building_ground_area
    assert (area[city.refuges] > np.median(area)).all()
    xy = city.building_xy[city.refuges]
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1)[np.triu_indices(len(xy), 1)]
    assert gaps.min() > 0.2 * max(city.extent())


def test_fire_points_away_from_refuges(city: City) -> None:
    d = np.linalg.norm(
        city.building_xy[city.population.fire_points, None] - city.building_xy[None, city.refuges], axis=-1
    )
    assert d.min() >= DEFAULT.fire_point_min_distance


def test_attribute_mix(city: City) -> None:
    w = city.road_width
    assert ((w >= 8) & (w <= 12)).sum() >= 0.05 * len(w)  # a few wide avenues
    assert ((w >= 4) & (w <= 7)).mean() > 0.5  # mostly streets
    assert (w <= 3).sum() >= 0.03 * len(w)  # some lanes
    mat = np.bincount(city.building_material, minlength=3) / city.n_buildings
    assert mat[0] > 0.5 and mat[1] > 0.03 and mat[2] > 0.03
    assert city.building_floors.min() >= 1 and city.building_floors.max() <= 5
    assert len(np.unique(city.building_floors)) >= 4
    # taller downtown: the tallest buildings stand nearer the middle than the lowest ones
    centre = city.node_xy.mean(axis=0)
    r = np.linalg.norm(city.building_xy - centre, axis=1)
    assert r[city.building_floors >= 4].mean() < r[city.building_floors == 1].mean()
    sides = [len(p) for p in city.building_footprint]
    assert set(sides) <= {4, 6} and sides.count(6) >= 10  # rectangles and a few L-shapes
    area = city.building_ground_area
    assert area.min() >= 36.0 and area.max() / np.median(area) > 2.0


def test_road_lengths_match_geometry(city: City) -> None:
    geo = np.linalg.norm(city.node_xy[city.road_head] - city.node_xy[city.road_tail], axis=1)
    np.testing.assert_allclose(city.road_length, geo)
    assert city.road_length.min() > 5.0
    assert (city.road_head != city.road_tail).all()


# ----------------------------------------------------------------------------- graph


def test_road_graph_connected(city: City) -> None:
    graph = coo_matrix((np.ones(city.n_roads), (city.road_head, city.road_tail)), shape=(city.n_nodes,) * 2)
    n, _ = connected_components(graph, directed=False)
    assert n == 1
    deg = node_degree(city.n_nodes, city.road_head, city.road_tail)
    assert deg.min() >= 1  # no stray nodes
    assert (deg == 1).sum() >= 5  # dead ends exist
    assert (deg == 2).sum() >= 100  # bends and mid-block nodes
    assert (deg >= 5).sum() >= 5  # diagonal avenues meet the grid at junctions


def test_roads_meet_only_at_nodes(city: City) -> None:
    """The map is planar: no two roads cross between nodes."""
    a, b = city.node_xy[city.road_head], city.node_xy[city.road_tail]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    for r in range(city.n_roads):
        near = np.flatnonzero(np.all((lo <= hi[r]) & (hi >= lo[r]), axis=1))
        for s in near[near > r]:
            if {city.road_head[r], city.road_tail[r]} & {city.road_head[s], city.road_tail[s]}:
                continue
            assert not _segments_cross(a[r], b[r], a[s], b[s]), (r, s)


# ----------------------------------------------------------------------------- buildings


def test_footprints_clear_of_roads(city: City) -> None:
    """Distance from every road segment near a sampled footprint exceeds half its width."""
    rng = np.random.default_rng(7)
    sample = rng.choice(city.n_buildings, 400, replace=False)
    a, b = city.node_xy[city.road_head], city.node_xy[city.road_tail]
    checked = 0
    for k in sample:
        poly = city.building_footprint[k]
        reach = 0.5 * city.road_width + 30.0
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        near = np.flatnonzero(
            np.all((np.minimum(a, b) - reach[:, None] <= hi) & (np.maximum(a, b) + reach[:, None] >= lo), axis=1)
        )
        for r in near:
            assert _seg_poly_distance(a[r], b[r], poly) > 0.5 * city.road_width[r], (k, r)
            checked += 1
    assert checked > 400


def test_footprints_do_not_overlap(city: City) -> None:
    lo = np.array([p.min(axis=0) for p in city.building_footprint])
    hi = np.array([p.max(axis=0) for p in city.building_footprint])
    overlap = np.all((lo[:, None] < hi[None]) & (lo[None] < hi[:, None]), axis=-1)
    np.fill_diagonal(overlap, False)
    assert not overlap.any()


def test_footprints_counter_clockwise_and_xy_inside(city: City) -> None:
    for poly, xy in zip(city.building_footprint, city.building_xy, strict=True):
        x, y = poly[:, 0], poly[:, 1]
        assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0
        assert _inside(xy, poly)


def test_entrances_are_nearby_road_nodes(city: City) -> None:
    e = city.building_entrance
    assert e.min() >= 0 and e.max() < city.n_nodes
    deg = node_degree(city.n_nodes, city.road_head, city.road_tail)
    assert (deg[e] >= 1).all()
    dist = np.array(
        [
            min(_point_seg(city.node_xy[n], poly[k], poly[(k + 1) % len(poly)]) for k in range(len(poly)))
            for n, poly in zip(e, city.building_footprint, strict=True)
        ]
    )
    assert dist.max() <= 60.0
    assert np.median(dist) < 25.0


# ----------------------------------------------------------------------------- determinism and scaling


def _arrays(c: City) -> list[np.ndarray]:
    pop = c.population
    return [
        c.node_xy,
        c.road_head,
        c.road_tail,
        c.road_width,
        c.building_xy,
        np.concatenate(c.building_footprint),
        c.building_floors,
        c.building_material,
        c.building_entrance,
        c.refuges,
        pop.civilians,
        pop.fire_brigades,
        pop.police_forces,
        pop.ambulance_teams,
        pop.fire_points,
    ]


def test_deterministic(city: City) -> None:
    again = generate_city(DEFAULT, seed=0)
    for x, y in zip(_arrays(city), _arrays(again), strict=True):
        np.testing.assert_array_equal(x, y)
    other = generate_city(DEFAULT, seed=1)
    assert other.n_nodes != city.n_nodes or not np.array_equal(other.node_xy, city.node_xy)
    assert not np.array_equal(other.building_floors[:500], city.building_floors[:500])


@pytest.mark.parametrize("target", [500, 5000])
def test_scales_with_target(target: int, city: City) -> None:
    big = generate_city(replace(DEFAULT, buildings=target), seed=3)
    assert abs(big.n_buildings - target) <= 0.2 * target
    ratio = target / city.n_buildings
    paths = build_paths(big.n_nodes, big.road_head, big.road_tail).n_paths
    base_paths = build_paths(city.n_nodes, city.road_head, city.road_tail).n_paths
    assert 0.7 * ratio <= big.n_roads / city.n_roads <= 1.3 * ratio
    assert 0.7 * ratio <= paths / base_paths <= 1.3 * ratio


def test_large_city_is_fast() -> None:
    start = time.perf_counter()
    c = generate_city(replace(DEFAULT, buildings=20000), seed=0)
    assert time.perf_counter() - start < 5.0
    assert abs(c.n_buildings - 20000) <= 0.15 * 20000


def test_small_and_empty_populations() -> None:
    c = generate_city(replace(DEFAULT, buildings=50, refuges=0, civilians=0, fire_points=0, fire_brigades=0), seed=5)
    assert c.n_buildings == 50 and len(c.refuges) == 0
    assert len(c.population.civilians) == 0 and len(c.population.fire_points) == 0
    assert len(c.population.police_forces) == 10


def test_bad_params_rejected() -> None:
    with pytest.raises(ValueError):
        CityParams(buildings=0)
    with pytest.raises(ValueError):
        CityParams(refuges=-1)
