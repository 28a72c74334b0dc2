"""Legacy and RSL21 scores (docs/model.md, Score)."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rescue_des.score import FIERYNESS_WEIGHT, building_area_saved, legacy_score, rsl21_score


def test_fieryness_weights_are_the_rcrs_ones():
    assert FIERYNESS_WEIGHT.tolist() == [1.0, 0.66, 0.33, 0.0, 0.90, 0.75, 0.50, 0.25, 0.0]


def test_legacy_score_by_hand():
    alive = np.array([True, True, False])
    hp = np.array([5000, 5000, 0])
    fiery = np.array([0, 8, 4, 1])
    area = np.array([100.0, 100.0, 200.0, 100.0])
    out = legacy_score(alive, hp, 30000, fiery, area, area.sum())
    b_ratio = (100 + 0 + 0.9 * 200 + 0.66 * 100) / 500
    assert out["humans_alive"] == 2
    assert out["hp_ratio"] == pytest.approx(1 / 3)
    assert out["building_ratio"] == pytest.approx(b_ratio)
    assert out["score"] == pytest.approx((2 + 1 / 3) * math.sqrt(b_ratio))
    # B₀ may be passed as the per-building array
    assert legacy_score(alive, hp, 30000, fiery, area, area)["score"] == pytest.approx(out["score"])


def test_intact_city_and_healthy_people_score_p_plus_one():
    out = legacy_score(np.ones(7, bool), np.full(7, 10000), 70000, np.zeros(4, int), np.ones(4), 4.0)
    assert out["score"] == pytest.approx(8.0)


def test_civilians_only_is_the_caller_passing_civilians():
    alive = np.array([True, True, True, False])
    hp = np.array([10000, 8000, 6000, 0])
    is_civ = np.array([True, False, True, True])
    fiery, area = np.zeros(2, int), np.ones(2)
    everyone = legacy_score(alive, hp, 40000, fiery, area, 2.0)
    civ = legacy_score(alive[is_civ], hp[is_civ], 30000, fiery, area, 2.0)
    assert everyone["humans_alive"] == 3 and civ["humans_alive"] == 2
    assert civ["hp_ratio"] == pytest.approx(16000 / 30000)


def test_a_burning_building_lowers_the_score():
    args = (np.ones(3, bool), np.full(3, 10000), 30000)
    area = np.array([50.0, 50.0])
    calm = legacy_score(*args, np.array([0, 0]), area, 100.0)["score"]
    fire = legacy_score(*args, np.array([0, 2]), area, 100.0)["score"]
    assert fire < calm


def test_edge_cases_and_bad_fieryness():
    out = legacy_score(np.zeros(0, bool), np.zeros(0), 0, np.zeros(0, int), np.zeros(0), 0.0)
    assert out == {"score": 0.0, "humans_alive": 0.0, "hp_ratio": 0.0, "building_ratio": 1.0}
    with pytest.raises(ValueError, match="fieryness"):
        building_area_saved(np.array([9]), np.ones(1))


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 50), st.integers(0, 30))
def test_legacy_score_bounds(seed, n_humans, n_buildings):
    rng = np.random.default_rng(seed)
    hp = rng.integers(0, 10001, n_humans) * (rng.random(n_humans) < 0.8)
    alive = hp > 0
    fiery = rng.integers(0, 9, n_buildings)
    area = rng.uniform(0, 500, n_buildings)
    out = legacy_score(alive, hp, 10000 * n_humans, fiery, area, area.sum())
    assert 0.0 <= out["score"] <= n_humans + 1 + 1e-9
    assert 0.0 <= out["hp_ratio"] <= 1.0
    assert 0.0 <= out["building_ratio"] <= 1.0
    assert out["score"] <= (out["humans_alive"] + 1) * math.sqrt(out["building_ratio"]) + 1e-9


def test_rsl21_score():
    assert rsl21_score(np.ones(5, bool), np.full(5, 10000)) == pytest.approx(5.0)
    assert rsl21_score(np.zeros(3, bool), np.zeros(3)) == 0.0
    assert rsl21_score(np.zeros(0, bool), np.zeros(0)) == 0.0
    alive = np.array([True, True, False, False])
    hp = np.array([10000, 10000, 0, 0])
    # N = the civilians counted (4): the health factor is exp(-5 · 0.5)
    assert rsl21_score(alive, hp) == pytest.approx(2 * math.exp(-2.5))
    assert rsl21_score(alive, hp, per="alive") == pytest.approx(2.0)
    with pytest.raises(ValueError, match="per"):
        rsl21_score(alive, hp, per="everyone")


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60))
def test_rsl21_bounds_and_monotone_in_hp(seed, n):
    rng = np.random.default_rng(seed)
    hp = rng.integers(0, 10001, n)
    alive = hp > 0
    score = rsl21_score(alive, hp)
    assert 0.0 <= score <= alive.sum() + 1e-9
    better = np.where(alive, np.minimum(hp + 500, 10000), 0)
    assert rsl21_score(alive, better) >= score - 1e-12


@pytest.mark.slow
def test_building_area_saved_is_the_same_whatever_the_blas_threads():
    """A long sum must not depend on the machine's cores: OpenBLAS's dot splits it over its
    threads, which changed its last bits (and a 20,000-building run's digest)."""
    code = (
        "import numpy as np; from rescue_des.score import building_area_saved;"
        "rng = np.random.default_rng(5); n = 400_000;"
        "print(building_area_saved(rng.integers(0, 9, n), rng.random(n) * 1000).hex())"
    )
    outs = set()
    for threads in ("1", "4"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
        outs.add(
            subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
        )
    assert len(outs) == 1, outs
