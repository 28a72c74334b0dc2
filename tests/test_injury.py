"""Damage growth and HP (docs/model.md, Injuries and health; RCRS misc: a rate above 0 grows, a refuge clears it)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rescue_des.hazards.injury import DamageState, InjuryParams, step_damage

P = InjuryParams()
F = np.zeros(1, dtype=bool)
T = np.ones(1, dtype=bool)
NO_FIRE = np.zeros(1)


def one(collapse=0.0, bury=0.0, fire=0.0, hp=10000):
    return DamageState(np.array([collapse]), np.array([bury]), np.array([fire]), np.array([hp]))


def test_growth_law_per_kind_with_the_drawn_noise():
    s = one(collapse=10.0, bury=4.0, fire=2.0)
    noise = np.random.default_rng(3).normal(0.1, 0.01, size=(3, 1))
    out = step_damage(s, F, np.array([5.0]), np.random.default_rng(3), P)
    assert out.collapse[0] == pytest.approx(10 + 2.5e-4 * 100 + 0.01 + noise[0, 0])
    assert out.bury[0] == pytest.approx(4 + 3.5e-5 * 16 + 0.01 + noise[1, 0])
    # this cycle's fire injury is added first, then the rate grows
    assert out.fire[0] == pytest.approx(7 + 2.5e-4 * 49 + 0.03 + noise[2, 0])
    assert out.hp[0] == 10000 - round(out.collapse[0] + out.bury[0] + out.fire[0])


def test_only_rates_above_zero_grow():
    healthy = step_damage(one(), F, NO_FIRE, np.random.default_rng(0), P)
    assert healthy.total[0] == 0.0 and healthy.hp[0] == 10000
    # a rate keeps growing whatever happens to the person (dug out, carried): only a refuge stops it
    hurt = step_damage(one(bury=5.0), F, NO_FIRE, np.random.default_rng(0), P)
    assert hurt.bury[0] > 5.0 and hurt.collapse[0] == 0 and hurt.fire[0] == 0
    burnt = step_damage(one(), F, np.array([20.0]), np.random.default_rng(0), P)
    assert burnt.fire[0] > 20.0 and burnt.bury[0] == 0 and burnt.hp[0] == 10000 - round(burnt.fire[0])


def test_refuge_clears_damage_and_keeps_hp():
    s = one(collapse=10.0, bury=1.0, fire=3.0, hp=7000)
    out = step_damage(s, T, np.array([5.0]), np.random.default_rng(0), P)
    assert out.total[0] == 0.0 and out.hp[0] == 7000
    again = step_damage(out, F, NO_FIRE, np.random.default_rng(0), P)  # left the refuge healed: stays so
    assert again.total[0] == 0.0 and again.hp[0] == 7000


def test_critical_injury_kills_and_the_dead_stay_dead():
    out = step_damage(one(collapse=10000.0), F, NO_FIRE, np.random.default_rng(0), P)
    assert out.hp[0] == 0 and not out.alive[0]
    again = step_damage(out, F, np.array([100.0]), np.random.default_rng(1), P)
    assert again.hp[0] == 0
    np.testing.assert_array_equal(again.total, out.total)


def test_untreated_serious_injury_is_fatal_within_a_run_but_not_at_once():
    s = DamageState.new(1, collapse=np.array([10.0]))
    rng = np.random.default_rng(0)
    hp = []
    for _ in range(300):
        s = step_damage(s, F, NO_FIRE, rng, P)
        hp.append(int(s.hp[0]))
    assert hp[49] > 8000
    assert hp[-1] == 0
    # RCRS's growth law: d = √(c/k)·tan(√(ck)·t + atan(d₀/√(c/k))) with c = l + 0.1 runs away near cycle 215
    c, k = 0.01 + 0.1, 2.5e-4
    runaway = (np.pi / 2 - np.arctan(10.0 / np.sqrt(c / k))) / np.sqrt(c * k)
    assert runaway - 40 < hp.index(0) < runaway


def test_same_seed_same_damage():
    def run(seed):
        rng = np.random.default_rng(seed)
        s = DamageState.new(50, collapse=rng.choice([0.0, 2.0, 10.0], 50))
        refuge = rng.random(50) < 0.3
        fire = np.where(rng.random(50) < 0.3, 5.0, 0.0)
        for _ in range(40):
            s = step_damage(s, refuge, fire, rng, P)
        return s

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(a.hp, b.hp)
    np.testing.assert_array_equal(a.collapse, b.collapse)
    assert not np.array_equal(a.collapse, c.collapse)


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
        refuge = rng.random(n) < rng.random()
        fire = np.where(rng.random(n) < rng.random(), rng.choice([5.0, 20.0, 100.0], n), 0.0)
        out = step_damage(s, refuge, fire, rng, P)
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
