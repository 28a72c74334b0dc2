"""Fire: energy balance, spread, water, fieryness (docs/model.md, Fire)."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rescue_des.hazards.fire as F
from rescue_des.hazards.fire import ALLOWED_TRANSITIONS, FireParams

P = FireParams()


def make(xy, side=12.0, floors=2, material=0, non_flammable=None):
    """Square buildings of the given side at ``xy``; returns (state, weights, walls)."""
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    side = np.broadcast_to(np.asarray(side, dtype=float), (n,))
    floors = np.broadcast_to(np.asarray(floors), (n,))
    material = np.broadcast_to(np.asarray(material), (n,))
    area, perim = side**2, 4 * side
    state = F.init_fire(area, floors, material, non_flammable, P)
    return state, F.neighbour_weights(xy, area, perim, P), F.wall_area(perim, floors, P)


def grid(n_side, pitch=20.0):
    k = np.arange(n_side) * pitch
    x, y = np.meshgrid(k, k)
    return np.column_stack([x.ravel(), y.ravel()])


def test_init_fire_volume_capacity_fuel():
    s = F.init_fire(np.array([100.0, 100.0, 100.0, 50.0]), np.array([2, 2, 2, 0]), np.array([0, 1, 2, 0]))
    volume = np.array([600.0, 600.0, 600.0, 150.0])  # floors 0 counts as 1
    np.testing.assert_allclose(s.capacity, volume * [1.1, 1.0, 1.5, 1.1])
    np.testing.assert_allclose(s.fuel0, volume * [2400, 800, 350, 2400])
    np.testing.assert_array_equal(s.fuel, s.fuel0)
    assert not s.energy.any() and not s.fieryness.any() and s.burnable.all()


def test_ignite_starts_at_one_and_a_half_ignition_point():
    s, _, _ = make([[0, 0], [50, 0]], non_flammable=np.array([False, True]))
    s2 = F.ignite(s, [0, 1], P)
    assert F.temperature(s2)[0] == pytest.approx(47 * 1.5)
    assert s2.fieryness.tolist() == [1, 0]
    assert s2.energy[1] == 0.0
    assert s.energy[0] == 0.0  # the input is left untouched


def test_weights_rows_bounded_nonnegative_no_self_and_radius():
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 600, (300, 2))
    area = rng.uniform(40, 400, 300)
    w = F.neighbour_weights(xy, area, None, P)
    assert w.shape == (300, 300)
    assert (w.data >= 0).all()
    assert np.asarray(w.sum(axis=1)).max() <= 1.0 + 1e-9
    assert w.diagonal().sum() == 0.0
    r, c = w.nonzero()
    assert np.linalg.norm(xy[r] - xy[c], axis=1).max() <= P.neighbour_radius


def test_weights_lone_pair_is_its_angular_share_and_nearer_buildings_shade():
    w = F.neighbour_weights(np.array([[0.0, 0.0], [20.0, 0.0]]), np.array([100.0, 100.0]), None, P)
    assert w[0, 1] == pytest.approx(2 * np.arctan(10 / 40) / (2 * np.pi))
    # a building behind another one on the same line of sight gets less than alone
    xy = np.array([[0.0, 0.0], [20.0, 0.0], [40.0, 0.0]])
    w3 = F.neighbour_weights(xy, np.full(3, 100.0), None, P)
    alone = F.neighbour_weights(xy[[0, 2]], np.full(2, 100.0), None, P)
    assert w3[0, 2] < 0.5 * alone[0, 1]
    assert w3[0, 1] > w3[0, 2]


def test_weights_growing_radii_equal_one_pass(monkeypatch):
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 800, (600, 2))
    area = rng.uniform(40, 400, 600)
    fast = F.neighbour_weights(xy, area, None, P)
    monkeypatch.setattr(F, "_RADII", ())
    slow = F.neighbour_weights(xy, area, None, P)
    assert abs(fast - slow).max() < 1e-9
    assert fast.nnz == slow.nnz


def test_ignited_building_heats_its_neighbour_not_a_far_one():
    s, w, walls = make([[0, 0], [18, 0], [600, 0]])
    s = F.ignite(s, 0, P)
    rng = np.random.default_rng(0)
    for _ in range(5):
        s = F.step(s, w, walls, P, rng)
    temp = F.temperature(s)
    assert temp[1] > 0.1
    assert temp[2] == 0.0
    assert s.fuel[0] < s.fuel0[0] and s.fuel[1] == s.fuel0[1]


def test_fire_spreads_through_a_wood_block_but_not_at_once():
    # two adjacent houses alight in a block of 100 two-storey wooden houses 4 m apart
    s, w, walls = make(grid(10, pitch=16.0), floors=2)
    s = F.ignite(s, [44, 45], P)
    rng = np.random.default_rng(1)
    ever = []
    for cycle in range(1, 101):
        s = F.step(s, w, walls, P, rng)
        if cycle in (10, 100):
            ever.append(int(((s.fieryness != 0) & (s.fieryness != 4)).sum()))
    assert ever[0] < 10
    assert ever[1] > 50


def test_a_lone_house_burns_out_alone():
    s, w, walls = make([[0.0, 0.0], [120.0, 0.0]])
    s = F.ignite(s, 0, P)
    rng = np.random.default_rng(2)
    for _ in range(200):
        s = F.step(s, w, walls, P, rng)
    assert s.fieryness.tolist() == [8, 0]


def test_non_flammable_never_ignites():
    xy = grid(5, pitch=14.0)
    mask = np.zeros(25, bool)
    mask[13] = True
    s, w, walls = make(xy, non_flammable=mask)
    s = F.ignite(s, [12, 14, 13], P)
    rng = np.random.default_rng(2)
    for _ in range(60):
        s = F.step(s, w, walls, P, rng)
        assert s.fieryness[13] == 0 and s.energy[13] == 0.0
    assert (s.fieryness[12], s.fieryness[14]) != (0, 0)


def test_cold_city_stays_cold():
    s, w, walls = make(grid(4))
    s2 = F.step(s, w, walls, P, np.random.default_rng(0))
    assert not s2.energy.any() and not s2.fieryness.any()
    np.testing.assert_array_equal(s2.fuel, s.fuel)


def test_step_needs_a_generator():
    s, w, walls = make(grid(2))
    with pytest.raises(ValueError, match="Generator"):
        F.step(s, w, walls, P, None)


def test_water_lowers_energy_and_extinguishes():
    s, w, walls = make([[0, 0]])
    s = F.ignite(s, 0, P)
    rng = np.random.default_rng(0)
    for _ in range(5):
        s = F.step(s, w, walls, P, rng)
    assert s.fieryness[0] == 1
    e0 = s.energy[0]
    s1, used = F.apply_water(s, 0, 100.0, P)
    assert used == 100.0
    assert s1.energy[0] == pytest.approx(e0 - 100.0 * P.water_energy)
    s2, used2 = F.apply_water(s1, 0, 1e9, P)
    assert used2 == pytest.approx(s1.energy[0] / P.water_energy)
    assert s2.energy[0] == 0.0 and F.temperature(s2)[0] == 0.0
    assert s2.fieryness[0] == 5 and s2.water_damage[0]
    # not burning: each unit removes 0.2 × water_energy
    warm = replace(s2, energy=np.array([1000.0]))
    s3, used3 = F.apply_water(warm, 0, 10.0, P)
    assert used3 == 10.0
    assert s3.energy[0] == pytest.approx(1000.0 - 10 * 0.2 * P.water_energy)


def test_extinguished_fieryness_keeps_the_fuel_band():
    s, _, _ = make([[0, 0]] * 3)
    s = F.ignite(s, [0, 1, 2], P)
    s = replace(s, fuel=s.fuel0 * np.array([0.9, 0.5, 0.1]))
    s = F.ignite(s, [0, 1, 2], P)
    assert s.fieryness.tolist() == [1, 2, 3]
    s, _ = F.apply_water(s, np.array([0, 1, 2]), 1e12, P)
    assert s.fieryness.tolist() == [5, 6, 7]


def test_one_step_energy_balance_is_exact():
    # a warm (not burning) big building beside a cold small one: only radiation and air
    xy = np.array([[0.0, 0.0], [25.0, 0.0]])
    side = np.array([20.0, 8.0])
    s, w, walls = make(xy, side=side)
    assert w[0, 1] != pytest.approx(w[1, 0])
    e0 = s.capacity[0] * 30.0
    s = replace(s, energy=np.array([e0, 0.0]))
    out = F.step(s, w, walls, P, np.random.default_rng(0))
    emitted = min(e0, (30.0 + 293.0) ** 4 * walls[0] * 0.011 * 5.67e-8)
    keep = 1.0 - P.air_loss
    assert out.energy[1] == pytest.approx(w[0, 1] * emitted * keep)
    assert out.energy[0] == pytest.approx((e0 - emitted) * keep)
    np.testing.assert_array_equal(out.fuel, s.fuel)


def test_a_burning_building_radiates_at_its_temperature_after_the_burn():
    """Burn comes first, so the fuel burnt this cycle already heats what the building radiates
    (module docstring, steps 1 then 2)."""
    params = replace(P, burn_rate_sd=0.0)  # the burn rate's normal factor is its mean, 0.15
    xy = np.array([[0.0, 0.0], [25.0, 0.0]])
    s, w, walls = make(xy, side=np.array([20.0, 8.0]))
    s = F.ignite(s, 0, params)
    cap, e0 = s.capacity[0], s.energy[0]
    t0 = e0 / cap  # 70.5: ignited at 1.5 × the ignition point
    consumed = s.fuel0[0] * t0 / 1000.0 * 0.15
    e1 = e0 + consumed
    t1 = e1 / cap  # about 23 degrees hotter than t0: wood holds 2400 fuel but 1.1 heat per m³
    assert t1 > t0 + 20
    emitted = (t1 + 293.0) ** 4 * walls[0] * 0.011 * 5.67e-8
    assert emitted < e1  # not capped by the energy it holds
    out = F.step(s, w, walls, params, np.random.default_rng(0))
    keep = 1.0 - params.air_loss
    assert out.fuel[0] == pytest.approx(s.fuel[0] - consumed)
    assert out.energy[1] == pytest.approx(w[0, 1] * emitted * keep, rel=1e-9)
    assert out.energy[0] == pytest.approx((e1 - emitted) * keep, rel=1e-9)


def test_water_on_a_warm_unburnt_building_is_water_damage():
    s, _, _ = make([[0, 0]])
    s = replace(s, energy=np.array([50 * 0.2 * P.water_energy + 1.0]))  # more than 50 units can remove
    s2, used = F.apply_water(s, 0, 50.0, P)
    assert used == 50.0 and s2.fieryness[0] == 4
    cold, used0 = F.apply_water(F.init_fire(np.ones(1), np.ones(1), np.zeros(1, int)), 0, 50.0, P)
    assert used0 == 0.0 and cold.fieryness[0] == 0


def test_water_array_form_and_checks():
    s, _, _ = make([[0, 0], [100, 0], [200, 0]])
    s = F.ignite(s, [0, 1, 2], P)
    s2, used = F.apply_water(s, np.array([0, 2]), np.array([10.0, 20.0]), P)
    np.testing.assert_allclose(used, [10.0, 20.0])
    assert s2.energy[1] == s.energy[1]
    with pytest.raises(ValueError, match="distinct"):
        F.apply_water(s, np.array([0, 0]), 1.0, P)


def test_burns_out_to_eight_and_never_reignites():
    s, w, walls = make([[0, 0]])
    s = F.ignite(s, 0, P)
    rng = np.random.default_rng(4)
    for _ in range(400):
        s = F.step(s, w, walls, P, rng)
        if s.fieryness[0] == 8:
            break
    assert s.fieryness[0] == 8 and s.fuel[0] == 0.0
    s2 = F.ignite(s, 0, P)
    s2 = F.step(s2, w, walls, P, rng)
    assert s2.fieryness[0] == 8


def test_same_seed_same_fire():
    def run(seed):
        s, w, walls = make(grid(6, pitch=15.0), material=np.arange(36) % 3)
        s = F.ignite(s, [0, 20], P)
        rng = np.random.default_rng(seed)
        for _ in range(40):
            s = F.step(s, w, walls, P, rng)
        return s

    a, b, c = run(5), run(5), run(6)
    np.testing.assert_array_equal(a.energy, b.energy)
    np.testing.assert_array_equal(a.fieryness, b.fieryness)
    assert not np.array_equal(a.energy, c.energy)


ops = st.lists(
    st.one_of(
        st.tuples(st.just("step"), st.integers(1, 8)),
        st.tuples(st.just("water"), st.integers(0, 10_000), st.floats(0.0, 50_000.0)),
        st.tuples(st.just("ignite"), st.integers(0, 10_000), st.just(0.0)),
    ),
    min_size=1,
    max_size=25,
)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 20), ops)
def test_random_steps_and_water_keep_invariants(seed, n, program):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 80, (n, 2))
    side = rng.uniform(5, 25, n)
    floors = rng.integers(0, 6, n)
    material = rng.integers(0, 3, n)
    mask = rng.random(n) < 0.15
    s = F.init_fire(side**2, floors, material, mask, P)
    w = F.neighbour_weights(xy, side**2, 4 * side, P)
    walls = F.wall_area(4 * side, floors, P)
    s = F.ignite(s, rng.integers(0, n, 2), P)
    for op in program:
        prev = s
        if op[0] == "step":
            for _ in range(op[1]):
                before = s
                s = F.step(s, w, walls, P, rng)
                check(before, s)
            continue
        if op[0] == "water":
            s, used = F.apply_water(s, op[1] % n, op[2], P)
            assert 0.0 <= used <= op[2]
            assert s.energy[op[1] % n] <= prev.energy[op[1] % n]
        else:
            s = F.ignite(s, op[1] % n, P)
        check(prev, s)


def check(before, after):
    assert np.all(after.energy >= 0.0)
    assert np.all(after.fuel >= 0.0)
    assert np.all(after.fuel <= before.fuel)
    assert np.all(after.fieryness[~after.burnable] == 0)
    for a, b in zip(before.fieryness.tolist(), after.fieryness.tolist(), strict=True):
        assert b in ALLOWED_TRANSITIONS[a], (a, b)


def test_allowed_transitions_are_what_the_rules_say():
    assert ALLOWED_TRANSITIONS[8] == {8}
    assert all(0 not in v for k, v in ALLOWED_TRANSITIONS.items() if k != 0)  # no way back to unburnt
    # fuel never rises: no move to a fuller band
    band = {0: 0, 4: 0, 1: 1, 5: 1, 2: 2, 6: 2, 3: 3, 7: 3, 8: 4}
    for a, targets in ALLOWED_TRANSITIONS.items():
        for b in targets:
            assert band[b] >= band[a] or (a in (0, 4) and b == 1)


@pytest.mark.slow
def test_20000_buildings_build_and_step_in_time():
    rng = np.random.default_rng(0)
    xy = grid(142, pitch=20.0) + rng.uniform(-1.5, 1.5, (142 * 142, 2))
    n = len(xy)
    side = rng.uniform(8, 16, n)
    floors = rng.integers(1, 4, n)
    t0 = time.perf_counter()
    w = F.neighbour_weights(xy, side**2, 4 * side, P)
    build = time.perf_counter() - t0
    s = F.ignite(F.init_fire(side**2, floors, np.zeros(n, int), None, P), np.arange(0, n, 500), P)
    walls = F.wall_area(4 * side, floors, P)
    t0 = time.perf_counter()
    for _ in range(10):
        s = F.step(s, w, walls, P, rng)
    one_step = (time.perf_counter() - t0) / 10
    assert build < 8.0, build
    assert one_step < 0.05, one_step


def test_air_loss_follows_the_map_kind_unless_the_scenario_sets_it():
    from rescue_des.engine import fire_params_for
    from rescue_des.scenario import Scenario

    generated = Scenario()
    from_file = Scenario().with_changes(**{"map.format": "legacy", "map.path": "somewhere"})
    assert fire_params_for(generated).air_loss == F.GENERATED_CITY_AIR_LOSS
    assert fire_params_for(from_file).air_loss == FireParams().air_loss
    assert FireParams().air_loss != F.GENERATED_CITY_AIR_LOSS
    assert fire_params_for(from_file.with_changes(**{"fire.air_loss": 0.2})).air_loss == 0.2
