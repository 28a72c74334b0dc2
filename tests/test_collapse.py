"""Earthquake damage, blockades, buriedness and collapse injuries (docs/model.md, Earthquake, Collapse and debris, Burial)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rescue_des.hazards import collapse as C

N = 20_000


def block_width(*args, **kwargs):
    """The block widths of ``blockades_with_length`` (most tests look at widths only)."""
    return C.blockades_with_length(*args, **kwargs)[0]


def binomial_ok(count: int, n: int, p: float, z: float = 4.5) -> bool:
    sd = np.sqrt(n * p * (1 - p))
    return abs(count - n * p) <= z * sd + 1e-9


@pytest.mark.parametrize(
    ("material", "expected"),
    [
        (0, {"destroyed": 0.20, "severe": 0.15, "moderate": 0.15, "slight": 0.10, "none": 0.40}),
        (1, {"destroyed": 0.20, "severe": 0.20, "moderate": 0.20, "slight": 0.20, "none": 0.20}),
        (2, {"destroyed": 0.35, "severe": 0.25, "moderate": 0.20, "slight": 0.10, "none": 0.10}),
    ],
)
def test_damage_class_probabilities_match_spec(material, expected):
    cls, _ = C.draw_damage(np.full(N, material), 1.0, np.random.default_rng(7))
    counts = np.bincount(cls, minlength=5)
    for name, p in expected.items():
        code = C.CLASS_NAMES.index(name)
        assert binomial_ok(int(counts[code]), N, p), (name, counts[code] / N, p)


def test_brokenness_follows_class_means():
    mat = np.random.default_rng(1).integers(0, 3, N)
    cls, b = C.draw_damage(mat, 1.0, np.random.default_rng(2))
    assert b.min() >= 0.0 and b.max() <= 100.0
    for code, mean in ((C.SLIGHT, 25.0), (C.MODERATE, 50.0), (C.SEVERE, 75.0)):
        sel = b[cls == code]
        assert abs(sel.mean() - mean) < 0.5
        assert abs(sel.std() - 5.0) < 0.5
    # clipped normals at the ends: E[min(X, 100)] and E[max(X, 0)] for sd 5
    assert abs(b[cls == C.DESTROYED].mean() - (100 - 5 * 0.3989)) < 0.5
    # RCRS collapse breaks damaged buildings only: an intact one stays at 0 (and buries nobody)
    assert not b[cls == C.NONE].any() and (b[cls > C.NONE] > 0).mean() > 0.99


def test_intensity_zero_means_no_damage_and_no_blockades():
    rng = np.random.default_rng(3)
    mat = rng.integers(0, 3, 500)
    cls, b = C.draw_damage(mat, 0.0, rng)
    assert not cls.any() and not b.any()
    city = random_city(np.random.default_rng(4), 500, 200)
    block = block_width(*city, b, rng)
    assert not block.any()
    assert not C.buriedness(mat, b, rng).any()
    assert not C.initial_injury(mat, b, np.zeros(500, bool), rng).any()


def test_intensity_scales_damage_probabilities_and_brokenness():
    mat = np.zeros(N, dtype=int)
    cls, b = C.draw_damage(mat, 0.5, np.random.default_rng(5))
    assert binomial_ok(int((cls > 0).sum()), N, 0.5 * 0.6)
    assert b.max() <= 50.0 + 1e-9
    cls2, b2 = C.draw_damage(mat, 2.0, np.random.default_rng(5))
    assert binomial_ok(int((cls2 > 0).sum()), N, 0.6)
    assert (b2 == 100.0).sum() > (cls2 == C.DESTROYED).sum()  # severe ones saturate too


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 3.0), st.floats(0.0, 3.0), st.integers(0, 2**32 - 1))
def test_damage_is_monotone_in_intensity_for_a_seed(s1, s2, seed):
    lo, hi = sorted((s1, s2))
    mat = np.random.default_rng(seed).integers(0, 3, 300)
    c_lo, b_lo = C.draw_damage(mat, lo, np.random.default_rng(seed))
    c_hi, b_hi = C.draw_damage(mat, hi, np.random.default_rng(seed))
    assert np.all(c_lo <= c_hi)
    assert np.all(b_lo <= b_hi + 1e-9)


def test_same_seed_same_draws_other_seed_other_draws():
    mat = np.random.default_rng(0).integers(0, 3, 1000)
    city = random_city(np.random.default_rng(1), 1000, 400)

    def run(seed):
        rng = np.random.default_rng(seed)
        cls, b = C.draw_damage(mat, 1.0, rng)
        block = block_width(*city, b, rng)
        return cls, b, block, C.buriedness(mat, b, rng), C.initial_injury(mat, b, mat == 1, rng)

    a, b, c = run(11), run(11), run(12)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[1], c[1])


def test_negative_intensity_is_rejected():
    with pytest.raises(ValueError, match="intensity"):
        C.draw_damage(np.zeros(3, int), -1.0, np.random.default_rng(0))


# ----------------------------------------------------------------------------- blockades


def random_city(rng, n_buildings, n_nodes, span=500.0):
    """(road_head, road_tail, road_width, node_xy, building_xy, entrance, floors): a random graph."""
    node_xy = rng.uniform(0, span, (n_nodes, 2))
    head = rng.integers(0, n_nodes, 2 * n_nodes)
    tail = (head + rng.integers(1, n_nodes, 2 * n_nodes)) % n_nodes
    width = rng.uniform(1.0, 12.0, len(head))
    building_xy = rng.uniform(0, span, (n_buildings, 2))
    entrance = rng.integers(0, n_nodes, n_buildings)
    floors = rng.integers(1, 8, n_buildings)
    return head, tail, width, node_xy, building_xy, entrance, floors


def test_blockade_geometry_by_hand():
    # nodes 0-1-2 along x (50 m roads), node 3 far away; building at (10, 5) entering node 0.
    node_xy = np.array([[0.0, 0.0], [50.0, 0.0], [100.0, 0.0], [1000.0, 0.0]])
    head, tail = np.array([0, 1, 2]), np.array([1, 2, 3])
    width = np.array([6.0, 6.0, 6.0])
    bxy = np.array([[80.0, 3.0]])  # 3 m from the midpoint (75, 0) of road 1
    floors, brokenness = np.array([5]), np.array([100.0])
    d = C.spread_distance(floors, brokenness, np.random.default_rng(9))[0]
    assert 3.5 <= d <= 14.0
    block = block_width(head, tail, width, node_xy, bxy, np.array([0]), floors, brokenness, np.random.default_rng(9))
    assert block[0] == pytest.approx(min(d, 6.0))  # incident to the entrance
    assert block[1] == pytest.approx(min(max(d - 3.0, 0.0), 6.0))  # midpoint 3 m away
    assert block[2] == 0.0  # midpoint 470 m away


def test_incident_road_is_not_counted_twice():
    # the building stands 1 m from the midpoint of the road its entrance is on
    node_xy = np.array([[0.0, 0.0], [10.0, 0.0]])
    head, tail, width = np.array([0]), np.array([1]), np.array([30.0])
    bxy, floors, b = np.array([[5.0, 1.0]]), np.array([5]), np.array([100.0])
    d = C.spread_distance(floors, b, np.random.default_rng(2))[0]
    block = block_width(head, tail, width, node_xy, bxy, np.array([0]), floors, b, np.random.default_rng(2))
    assert block[0] == pytest.approx(d)


def test_widest_blockade_wins_and_is_clipped_to_width():
    # two roads far apart: road 0 (nodes 0-1) faced by buildings 0 and 1, road 1 (nodes 2-3) by building 2
    node_xy = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 1000.0], [100.0, 1000.0]])
    head, tail = np.array([0, 2]), np.array([1, 3])
    bxy = np.array([[10.0, -20.0], [20.0, -20.0], [10.0, 1020.0]])
    entrance = np.array([0, 0, 2])
    floors, b = np.array([1, 3, 2]), np.array([100.0, 100.0, 100.0])
    d = C.spread_distance(floors, b, np.random.default_rng(1))
    assert d[1] > d[0] > 0 and d[2] > 0  # building 1 drops the widest debris on road 0
    block = block_width(head, tail, np.array([30.0, 30.0]), node_xy, bxy, entrance, floors, b, np.random.default_rng(1))
    assert block[0] == pytest.approx(d[1])  # the widest of the two blocks wins (they do not add up)
    assert block[1] == pytest.approx(d[2])  # the third building blocks its own road only
    narrow = min(d[1], d[2]) / 2
    clipped = block_width(
        head, tail, np.array([narrow, 30.0]), node_xy, bxy, entrance, floors, b, np.random.default_rng(1)
    )
    assert clipped[0] == narrow and clipped[1] == pytest.approx(d[2])  # clipped to the road's own width


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60), st.integers(2, 40), st.floats(0.0, 2.0))
def test_block_width_between_zero_and_road_width(seed, n_b, n_n, intensity):
    rng = np.random.default_rng(seed)
    head, tail, width, node_xy, bxy, ent, floors = random_city(rng, n_b, n_n, span=60.0)
    mat = rng.integers(0, 3, n_b)
    _, b = C.draw_damage(mat, intensity, rng)
    block = block_width(head, tail, width, node_xy, bxy, ent, floors, b, rng)
    assert block.shape == width.shape
    assert np.all(block >= 0.0)
    assert np.all(block <= width)
    assert np.all(C.repair_cost(block, np.ones_like(block)) >= 0.0)


def test_blockades_for_20000_buildings():
    rng = np.random.default_rng(0)
    head, tail, width, node_xy, bxy, ent, floors = random_city(rng, 20_000, 20_000, span=5000.0)
    _, b = C.draw_damage(rng.integers(0, 3, 20_000), 1.0, rng)
    block = block_width(head, tail, width, node_xy, bxy, ent, floors, b, rng)
    assert (block > 0).mean() > 0.1


def test_repair_cost_and_passable():
    np.testing.assert_allclose(C.repair_cost(np.array([0.0, 2.0]), np.array([10.0, 7.5])), [0.0, 15.0])
    width = np.array([6.0, 6.0, 6.0, 1.5, 3.0])
    block = np.array([0.0, 4.0, 4.5, 0.0, 0.5])
    assert C.passable(width, block).tolist() == [True, True, False, True, True]
    assert C.passable(width, block, passage_width=3.0).tolist() == [True, False, False, True, False]


def test_the_lanes_rule_is_rcrs_legacy_traffics():
    """Lane width = width / all lanes; the block covers half its width from each side; a lane is
    lost once that half covers half of it (rounding half up); the road passes while a direction
    keeps a lane. Worked by hand: a 3 m road of 1 + 1 lanes (1.5 m each) loses its lane at a
    1.5 m block; an 8 m road of 2 + 2 lanes (2 m each) loses one lane at 2 m and both at 6 m."""
    width = np.array([3.0, 3.0, 8.0, 8.0, 8.0, 8.0, 6.0, 6.0, 3.0])
    block = np.array([1.49, 1.5, 1.99, 2.0, 5.99, 6.0, 0.0, 4.0, 3.0])
    lanes = np.array([[1, 1], [1, 1], [2, 2], [2, 2], [2, 2], [2, 2], [1, 1], [2, 0], [0, 0]])
    got = C.passable(width, block, 3.0, lanes).tolist()
    # one-way 6 m road of 2 lanes (3 m each): a 4 m block covers 2 m a side, 0.67 of a lane: one lost
    # no lanes recorded: the width rule (3 m − 3 m block < 3 m: closed)
    assert got == [True, False, True, True, True, False, True, True, False]
    assert C.passable(width, block, 3.0, None).tolist() == C.passable(width, block, 3.0).tolist()
    assert C.lanes_for("width", lanes) is None and C.lanes_for("lanes", lanes) is lanes
    # exactly one and a half lanes' half, in millimetres as RCRS counts: 834 / 2 / (1112 / 4) = 1.5,
    # rounded up to 2 of 2 lanes lost (in metres the quotient lands just under 1.5)
    assert C.passable(np.array([1.112]), np.array([0.834]), 3.0, np.array([[2, 2]])).tolist() == [False]


# ----------------------------------------------------------------------------- people


def test_buriedness_table_for_wood_and_rarity_for_others():
    rng = np.random.default_rng(0)
    b = np.array([0.0, 0.5, 25.0, 25.1, 50.0, 50.1, 100.0])
    wood = C.buriedness(np.zeros(7, int), b, rng)
    assert wood.tolist() == [0, 20, 20, 30, 30, 60, 60]
    for material, values in ((1, (20, 35, 70)), (2, (35, 60, 80))):
        for brokenness, value in zip((10.0, 40.0, 90.0), values, strict=True):
            got = C.buriedness(np.full(N, material), np.full(N, brokenness), rng)
            assert set(np.unique(got)) <= {0, value}
            assert binomial_ok(int((got > 0).sum()), N, 0.008)


@pytest.mark.parametrize("brokenness", [10.0, 40.0, 90.0])
def test_collapse_injury_is_rcrs_misc_table_for_wood_at_every_degree(brokenness):
    d0 = C.initial_injury(np.zeros(N, int), np.full(N, brokenness), np.zeros(N, bool), np.random.default_rng(3))
    for value, p in ((2.0, 0.5), (10.0, 0.3), (10000.0, 0.02), (0.0, 0.18)):
        assert binomial_ok(int((d0 == value).sum()), N, p), value
    # rescue agents take 0.2 of it, truncated to an integer: 2 → 0, 10 → 2, 10000 → 2000
    agents = C.initial_injury(np.zeros(N, int), np.full(N, brokenness), np.ones(N, bool), np.random.default_rng(3))
    np.testing.assert_array_equal(agents, np.floor(0.2 * d0))
    assert set(np.unique(agents)) == {0.0, 2.0, 2000.0}


def test_collapse_injury_is_rarer_in_steel_and_concrete_and_none_when_intact():
    rng = np.random.default_rng(4)
    assert not C.initial_injury(np.full(N, 2), np.zeros(N), np.zeros(N, bool), rng).any()
    concrete = C.initial_injury(np.full(N, 2), np.full(N, 90.0), np.zeros(N, bool), rng)
    assert set(np.unique(concrete)) == {0.0, 2.0, 10.0, 10000.0}
    for value, p in ((2.0, 0.1), (10.0, 0.03), (10000.0, 0.005)):
        assert binomial_ok(int((concrete == value).sum()), N, p), value


def test_bury_injury_is_rcrs_misc_table():
    d0 = C.bury_injury(np.zeros(N, bool), np.random.default_rng(5))
    for value, p in ((3.0, 0.4), (15.0, 0.5), (100.0, 0.1)):
        assert binomial_ok(int((d0 == value).sum()), N, p), value
    np.testing.assert_array_equal(C.bury_injury(np.ones(N, bool), np.random.default_rng(5)), np.floor(0.2 * d0))


def test_fire_injury_spares_brigades_only():
    rng = np.random.default_rng(6)
    civ = C.fire_injury(np.zeros(N, bool), np.zeros(N, bool), rng)
    for value, p in ((5.0, 0.4), (20.0, 0.2), (100.0, 0.1), (0.0, 0.3)):
        assert binomial_ok(int((civ == value).sum()), N, p), value
    ambulances = C.fire_injury(np.ones(N, bool), np.zeros(N, bool), np.random.default_rng(6))
    brigades = C.fire_injury(np.ones(N, bool), np.ones(N, bool), np.random.default_rng(6))
    np.testing.assert_array_equal(ambulances, civ)  # misc.injury.fire.multiplier.ambulance = 1
    np.testing.assert_array_equal(brigades, np.floor(0.2 * civ))


def test_blocked_length_is_frontage_plus_spread_clipped_to_road():
    # node 1 joins a 3 m road (0) and a 97 m road (1); both buildings enter at node 1
    node_xy = np.array([[0.0, 0.0], [3.0, 0.0], [100.0, 0.0]])
    head, tail, width = np.array([0, 1]), np.array([1, 2]), np.array([8.0, 8.0])
    floors, b = np.array([4]), np.array([100.0])
    d = C.spread_distance(floors, b, np.random.default_rng(4))[0]

    def blocks(bxy):
        return C.blockades_with_length(
            head, tail, width, node_xy, np.array([bxy]), np.array([1]), floors, b, np.random.default_rng(4), 12.0
        )

    block, length = blocks([1.5, 4.0])  # faces the short road
    assert block[0] == pytest.approx(min(d, 8.0)) and block[1] == 0.0
    assert length[0] == pytest.approx(3.0)  # covered whole
    block, length = blocks([50.0, 5.0])  # faces the long road
    assert block[1] == pytest.approx(min(d, 8.0)) and block[0] == 0.0
    assert length[1] == pytest.approx(12.0 + 2 * d)  # the debris front only
