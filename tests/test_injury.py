"""Damage growth and HP (SPEC §5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rescue_des.hazards.injury import DamageState, InjuryParams, step_damage

P = InjuryParams()
F = np.zeros(1, dtype=bool)
T = np.ones(1, dtype=bool)


def one(collapse=0.0, bury=0.0, fire=0.0, hp=10000):
    return DamageState(np.array([collapse]), np.array([bury]), np.array([fire]), np.array([hp]))


def test_growth_law_per_kind_with_the_drawn_noise():
    s = one(collapse=10.0, bury=4.0, fire=2.0)
    noise = np.random.default_rng(3).normal(0.1, 0.01, size=(3, 1))
    out = step_damage(s, F, T, T, np.random.default_rng(3), P)
    assert out.collapse[0] == pytest.approx(10 + 2.5e-4 * 100 + 0.01 + noise[0, 0])
    assert out.bury[0] == pytest.approx(4 + 3.5e-5 * 16 + 0.01 + noise[1, 0])
    assert out.fire[0] == pytest.approx(2 + 2.5e-4 * 4 + 0.03 + noise[2, 0])
    assert out.hp[0] == 10000 - round(out.collapse[0] + out.bury[0] + out.fire[0])


def test_only_active_kinds_grow():
    healthy = step_damage(one(), F, F, F, np.random.default_rng(0), P)
    assert healthy.total[0] == 0.0 and healthy.hp[0] == 10000
    buried = step_damage(one(), F, F, T, np.random.default_rng(0), P)
    assert buried.bury[0] > 0 and buried.collapse[0] == 0 and buried.fire[0] == 0
    burning = step_damage(one(), F, T, F, np.random.default_rng(0), P)
    assert burning.fire[0] > 0 and burning.bury[0] == 0
    # freed and out of the fire: the rates stay but stop growing
    after = step_damage(one(bury=5.0, fire=3.0), F, F, F, np.random.default_rng(0), P)
    assert (after.bury[0], after.fire[0]) == (5.0, 3.0)
    assert after.hp[0] == 10000 - 8


def test_refuge_stops_growth_and_decays():
    s = one(collapse=10.0, bury=1.0, fire=0.015)
    out = step_damage(s, T, T, T, np.random.default_rng(0), P)
    assert out.collapse[0] == 5.0 and out.bury[0] == 0.5 and out.fire[0] == 0.0
    assert out.hp[0] == 10000 - round(5.5)
    for _ in range(30):
        out = step_damage(out, T, F, F, np.random.default_rng(0), P)
    assert out.total[0] == 0.0


def test_critical_injury_kills_and_the_dead_stay_dead():
    out = step_damage(one(collapse=10000.0), F, F, F, np.random.default_rng(0), P)
    assert out.hp[0] == 0 and not out.alive[0]
    again = step_damage(out, F, T, T, np.random.default_rng(1), P)
    assert again.hp[0] == 0
    np.testing.assert_array_equal(again.total, out.total)


def test_untreated_serious_injury_is_fatal_within_a_run_but_not_at_once():
    s = DamageState.new(1, collapse=np.array([10.0]))
    rng = np.random.default_rng(0)
    hp = []
    for _ in range(300):
        s = step_damage(s, F, F, F, rng, P)
        hp.append(int(s.hp[0]))
    assert hp[49] > 8000
    assert hp[-1] == 0


def test_same_seed_same_damage():
    def run(seed):
        rng = np.random.default_rng(seed)
        s = DamageState.new(50, collapse=rng.choice([0.0, 2.0, 10.0], 50))
        masks = rng.random((3, 50)) < 0.3
        for _ in range(40):
            s = step_damage(s, masks[0], masks[1], masks[2], rng, P)
        return s

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(a.hp, b.hp)
    np.testing.assert_array_equal(a.collapse, b.collapse)
    assert not np.array_equal(a.bury, c.bury)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.integers(1, 60))
def test_hp_never_rises_and_dead_stay_dead(seed, n, cycles):
    rng = np.random.default_rng(seed)
    s = DamageState(
        collapse=rng.choice([0.0, 0.4, 2.0, 10.0, 40.0, 10000.0], n),
        bury=rng.choice([0.0, 1.0, 30.0], n),
        fire=rng.choice([0.0, 5.0], n),
        hp=rng.integers(0, 10001, n),
    )
    for _ in range(cycles):
        refuge, burning, buried = rng.random((3, n)) < rng.random(3)[:, None]
        out = step_damage(s, refuge, burning, buried, rng, P)
        assert out.hp.dtype.kind == "i"
        assert np.all(out.hp <= s.hp)
        assert np.all(out.hp >= 0)
        dead = s.hp == 0
        assert np.all(out.hp[dead] == 0)
        np.testing.assert_array_equal(out.total[dead], s.total[dead])
        assert np.all(out.collapse >= 0) and np.all(out.bury >= 0) and np.all(out.fire >= 0)
        # outside a refuge no rate of a living person falls
        out_alive = ~refuge & ~dead
        assert np.all(out.total[out_alive] >= s.total[out_alive] - 1e-9)
        s = out
