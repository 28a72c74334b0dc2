"""The two learning rules: PRL (the PRL paper, eqs. 1–2) and BELBIC (the BELBIC paper, eqs. 2–9), by hand and under abuse."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rescue_des.police.features import N_FEATURES
from rescue_des.police.learner import CycleContext, DecisionContext, RewardContext
from rescue_des.police.learners import make_learner
from rescue_des.police.learners.belbic import (
    Belbic,
    BelbicConfig,
    alpha_from_output,
    belbic_step,
    second_derivative,
    sensory_input,
)
from rescue_des.police.learners.prl import Choice, Prl, PrlConfig, prl_step


class FakePolice:
    """What a learner may know of its police (a score estimate, the reports per cycle, the target),
    handed over as the police hands it: a ``CycleContext`` per cycle."""

    def __init__(self, scores: dict[int, float] | None = None, reports: dict[int, float] | None = None):
        self.scores = scores or {}
        self.reports = reports or {}
        self.cycle = 0
        self.target: int | None = None

    def at(self, cycle: int) -> CycleContext:
        return CycleContext(cycle, self.target, self.reports, estimate=lambda: self.scores.get(cycle, 0.0))


def feed_belbic(learner: Belbic, police: FakePolice, cycles, features=None, value=None) -> list[dict | None]:
    out = []
    for c in cycles:
        police.cycle = c
        if features is not None:
            learner.on_decision(DecisionContext(np.asarray(features, float), 0, float(value), c))
        out.append(learner.on_cycle(police.at(c)))
    return out


# ---- PRL -------------------------------------------------------------------------------------
def test_prl_update_follows_spec_11_by_hand():
    """Δαₖ = γ · R · sign(V) · αₖ Pₖ / V with γ = 0.05, R = 3, V = 30.

    α = [2, 1, 1, 1, 1, 1, 1, 0.5], P = [5, 2, 0, 10, 0, 0, 4, 8]
    V = 2·5 + 1·2 + 0 + 1·10 + 0 + 0 + 1·4 + 0.5·8 = 10 + 2 + 10 + 4 + 4 = 30
    γR/V = 0.15/30 = 0.005, so Δα = 0.005 · αP = 0.005 · [10, 2, 0, 10, 0, 0, 4, 4]
         = [0.05, 0.01, 0, 0.05, 0, 0, 0.02, 0.02]   (sums to γR = 0.15)
    """
    learner = Prl.fresh(PrlConfig(gamma=0.05))
    learner.alpha = np.array([2, 1, 1, 1, 1, 1, 1, 0.5])
    P = np.array([5, 2, 0, 10, 0, 0, 4, 8], float)
    learner.on_decision(DecisionContext(P, 3, 30.0, 10, path=42))
    parts = {"requesters": 1.0, "agents_passed": 2.0, "civilians_passed": 0.0}
    update = learner.on_reward(RewardContext(42, 3.0, parts))
    expected = [2.05, 1.01, 1.0, 1.05, 1.0, 1.0, 1.02, 0.52]
    np.testing.assert_allclose(update["alpha_after"], expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(learner.alpha, expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(update["alpha_before"], [2, 1, 1, 1, 1, 1, 1, 0.5])
    assert update["signals"] == {"reward": 3.0, "reward_used": 3.0, "V": 30.0, **parts}


def test_prl_caps_the_reward_and_skips_what_cannot_teach():
    learner = Prl.fresh(PrlConfig(gamma=0.05, reward_cap=10.0))
    P = np.full(N_FEATURES, 5.0)  # V = 40 at α = 1: each share is 1/8
    learner.on_decision(DecisionContext(P, 0, 40.0, 1, path=1))
    update = learner.on_reward(RewardContext(1, 25.0))
    np.testing.assert_allclose(update["alpha_after"], 1 + 0.05 * 10 / 8)  # R′ = min(25, 10)
    for reward in (0.0, -3.0, math.inf, math.nan):  # the paper's rewards are positive only
        learner.on_decision(DecisionContext(P, 0, 40.0, 2, path=2))
        assert learner.on_reward(RewardContext(2, reward)) is None
    learner.on_decision(DecisionContext(np.zeros(N_FEATURES), 0, 0.0, 3, path=3))  # V = 0: no shares to give
    assert learner.on_reward(RewardContext(3, 2.0)) is None
    assert learner.on_reward(RewardContext(99, 2.0)) is None  # a path no decision chose


def test_prl_finds_the_decision_of_each_path_even_when_settled_late():
    learner = Prl.fresh()
    police = FakePolice()
    first, second = np.eye(N_FEATURES)[0] * 10, np.eye(N_FEATURES)[7] * 10
    learner.on_decision(DecisionContext(first, 0, 10.0, 1))  # the police names no path: bound to its target
    police.target = 5
    learner.on_cycle(police.at(2))
    learner.on_decision(DecisionContext(second, 0, 10.0, 3, path=6))
    update = learner.on_reward(RewardContext(5, 1.0))  # the reward of path 5 comes after the next decision
    assert np.flatnonzero(update["alpha_after"] != update["alpha_before"]).tolist() == [0]
    update = learner.on_reward(RewardContext(6, 1.0))
    assert np.flatnonzero(update["alpha_after"] != update["alpha_before"]).tolist() == [7]
    learner.on_decision(DecisionContext(first, 0, 10.0, 4))  # cleared before any on_cycle: the unbound last decision
    update = learner.on_reward(RewardContext(8, 1.0))
    assert update is not None and update["alpha_after"][0] > update["alpha_before"][0]


def test_prl_shares_use_alpha_as_it_was_at_the_decision():
    """A reward settled after other updates is split by the α of its own decision, so its step
    still sums to γ·R′ (the module docstring's choice); the step is added to the α of now."""
    cfg = PrlConfig(gamma=0.05)
    at_decision = np.ones(N_FEATURES)
    choice = Choice(features=np.full(N_FEATURES, 2.0), alpha=at_decision, value=16.0, cycle=2)  # V = 16
    now = np.array([1.2, 1, 1, 1, 1, 1, 1, 3.0])  # α moved since, by other rewards
    step = prl_step(now, choice, 8.0, cfg) - now
    # Δαₖ = 0.05 · 8 · 1 · 2 / 16 = 0.05 for every k (by the α of now: 0.06 and 0.15)
    np.testing.assert_allclose(step, 0.05, rtol=0, atol=1e-12)
    assert step.sum() == pytest.approx(cfg.gamma * 8.0)


features_st = st.one_of(
    st.just([0.0] * N_FEATURES),
    st.just([10.0] * N_FEATURES),
    st.lists(st.floats(0.0, 10.0), min_size=N_FEATURES, max_size=N_FEATURES),
)
values_st = st.one_of(
    st.just(0.0), st.just(1e-300), st.just(1e300), st.just(-5.0), st.floats(-1e6, 1e6), st.just(math.inf)
)
rewards_st = st.one_of(
    st.just(0.0), st.just(1e300), st.just(-1e300), st.just(math.inf), st.just(math.nan), st.floats(-100, 100)
)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(features_st, values_st, rewards_st), min_size=1, max_size=60), st.sampled_from([0.05, 0.2]))
def test_prl_alpha_stays_finite_and_positive(steps, gamma):
    cfg = PrlConfig(gamma=gamma)
    learner = Prl.fresh(cfg)
    for i, (f, v, r) in enumerate(steps):
        learner.on_decision(DecisionContext(np.asarray(f), 0, v, i, path=i % 3))
        learner.on_reward(RewardContext(i % 3, r, {"requesters": r}))
        assert learner.alpha.shape == (N_FEATURES,)
        assert np.all(np.isfinite(learner.alpha))
        assert np.all(learner.alpha >= cfg.alpha_floor) and np.all(learner.alpha <= cfg.alpha_ceiling)


def test_prl_state_round_trip_gives_identical_updates():
    rng = np.random.default_rng(3)
    a = Prl.fresh(PrlConfig(gamma=0.2))
    for i in range(20):
        f = rng.uniform(0, 10, N_FEATURES)
        a.on_decision(DecisionContext(f, 0, float(f @ a.alpha), i, path=i))
        a.on_reward(RewardContext(i, float(rng.integers(0, 5))))
    b = Prl.fresh(PrlConfig(gamma=0.2))
    b.load(json.loads(json.dumps(a.state(), allow_nan=False)))
    np.testing.assert_array_equal(a.alpha, b.alpha)
    for i in range(20, 40):
        f = rng.uniform(0, 10, N_FEATURES)
        r = float(rng.integers(0, 5))
        for learner in (a, b):
            learner.on_decision(DecisionContext(f, 0, float(f @ learner.alpha), i, path=i))
            learner.on_reward(RewardContext(i, r))
        np.testing.assert_array_equal(a.alpha, b.alpha)
    assert a.state() == b.state()


# ---- BELBIC ----------------------------------------------------------------------------------
def test_belbic_step_follows_eqs_2_to_6_by_hand():
    """Two units, k₁ = 0.2, k₂ = 0.1, EC = 0.5.

    unit 0: SI = [1, 0.5, 0.4], G_a = [0.1, 0.2, 0], G_o = [0, 0.1, 0.1]
      A = 0.1 + 0.1 + 0 = 0.2;  O = 0 + 0.05 + 0.04 = 0.09;  MO = 0.11             (4, 5, 6)
      ΔG_a = 0.2 · max(0, 0.5 − 0.2) · SI = 0.06 · SI = [0.06, 0.03, 0.024]          (2)
      ΔG_o = 0.1 · (0.11 − 0.5) · SI = −0.039 · SI = [−0.039, −0.0195, −0.0156]       (3)
    unit 1: SI = [0.5, 0, 0.4], G_a = 0, G_o = [0.2, 0, 0]
      A = 0;  O = 0.1;  MO = −0.1
      ΔG_a = 0.2 · 0.5 · SI = [0.05, 0, 0.04]
      ΔG_o = 0.1 · (−0.1 − 0.5) · SI = −0.06 · SI = [−0.03, 0, −0.024]
    """
    G_a = np.array([[0.1, 0.2, 0.0], [0.0, 0.0, 0.0]])
    G_o = np.array([[0.0, 0.1, 0.1], [0.2, 0.0, 0.0]])
    SI = np.array([[1.0, 0.5, 0.4], [0.5, 0.0, 0.4]])
    A, O, MO, G_a2, G_o2 = belbic_step(G_a, G_o, SI, 0.5, 0.2, 0.1)  # noqa: E741
    np.testing.assert_allclose(A, [0.2, 0.0], atol=1e-12)
    np.testing.assert_allclose(O, [0.09, 0.1], atol=1e-12)
    np.testing.assert_allclose(MO, [0.11, -0.1], atol=1e-12)
    np.testing.assert_allclose(G_a2, [[0.16, 0.23, 0.024], [0.05, 0.0, 0.04]], atol=1e-12)
    np.testing.assert_allclose(G_o2, [[-0.039, 0.0805, 0.0844], [0.17, 0.0, -0.024]], atol=1e-12)
    # EC = −0.5 < A: the amygdala does not learn (max(0, ·) of eq. 2); O still moves MO toward EC
    _, _, _, G_a3, G_o3 = belbic_step(G_a, G_o, SI, -0.5, 0.2, 0.1)
    np.testing.assert_array_equal(G_a3[0], G_a[0])
    np.testing.assert_allclose(G_o3[0], G_o[0] + 0.1 * (0.11 + 0.5) * SI[0], atol=1e-12)


def test_sensory_input_is_eq_9_scaled_into_unit_range():
    alpha = np.array([2.0, 1, 1, 1, 1, 1, 1, 0.5])
    c = np.array([5.0, 2, 0, 10, 0, 0, 4, 8])
    V = float(alpha @ c)  # 30, Σα = 8.5
    SI = sensory_input(alpha, c, V)
    np.testing.assert_allclose(SI[:, 0], alpha / 2.0)
    np.testing.assert_allclose(SI[:, 1], alpha * c / 20.0)
    np.testing.assert_allclose(SI[:, 2], 30.0 / 85.0)
    assert np.all((SI >= 0) & (SI <= 1))
    assert np.all(sensory_input(alpha, c, 1e300)[:, 2] == 1.0) and np.all(sensory_input(alpha, c, -1)[:, 2] == 0)


def test_ec_is_minus_gamma_times_the_second_difference_of_ep():
    """β = 0.8, η = 1, γ = 0.5; Score 10, 12, 13, 11 at cycles 1–4; 2 reports heard in cycle 2.

    Pr folds a cycle once it is over: at cycle 3 Pr = 0.8·0 + 2 = 2, at cycle 4 Pr = 0.8·2 + 0 = 1.6
    Ep = Score − Pr = 10, 12, 11, 9.4
    EC(3) = −0.5 · (11 − 2·12 + 10) = −0.5 · (−3) = 1.5
    EC(4) = −0.5 · (9.4 − 2·11 + 12) = −0.5 · (−0.6) = 0.3
    """
    learner = Belbic.fresh(BelbicConfig(beta=0.8, eta=1.0, gamma=0.5, ec_clip=100.0))
    police = FakePolice(scores={1: 10.0, 2: 12.0, 3: 13.0, 4: 11.0}, reports={2: 2})
    out = feed_belbic(learner, police, [1, 2, 3, 4], features=[5.0] * N_FEATURES, value=40.0)
    assert out[0] is None and out[1] is None  # fewer than three Ep samples
    assert out[2]["signals"]["Pr"] == pytest.approx(2.0) and out[2]["signals"]["Cr"] == 2.0
    assert out[2]["signals"]["Ep"] == pytest.approx(11.0)
    assert out[2]["signals"]["EC"] == pytest.approx(1.5)
    assert out[3]["signals"]["Ep"] == pytest.approx(9.4)
    assert out[3]["signals"]["EC"] == pytest.approx(0.3)
    assert second_derivative([10.0, 12.0, 16.0], [1, 2, 4]) == 0.0  # uneven steps, linear Ep: no cue
    assert second_derivative([1.0, 4.0, 9.0], [1, 2, 3]) == 2.0  # t²


def test_belbic_waits_for_a_decision_and_three_samples_once_per_cycle():
    learner = Belbic.fresh()
    police = FakePolice(scores={c: float(c * c) for c in range(10)})
    assert feed_belbic(learner, police, [1, 2, 3, 4]) == [None] * 4  # no decision yet
    learner.on_decision(DecisionContext(np.full(N_FEATURES, 5.0), 0, 40.0, 4))
    police.cycle = 5
    assert learner.on_cycle(police.at(5)) is not None
    assert learner.on_cycle(police.at(5)) is None  # a second call in the same cycle


@pytest.mark.parametrize(("sign", "grows"), [(+1.0, True), (-1.0, False)])
def test_belbic_moves_alpha_of_the_contributing_coefficients(sign, grows):
    """Relief (Ep accelerating up, EC < 0) grows the α that made the chosen path; stress shrinks
    it; a characteristic the chosen path lacks (c = 0) keeps its α."""
    learner = Belbic.fresh()
    police = FakePolice(scores={c: sign * c * c / 4 for c in range(60)})
    c = np.array([10.0, 5, 0, 0, 0, 0, 0, 0])
    feed_belbic(learner, police, range(60), features=c, value=15.0)
    assert (learner.alpha[0] > 1.0) == grows and (learner.alpha[1] > 1.0) == grows
    assert abs(learner.alpha[0] - 1) > abs(learner.alpha[1] - 1) > 0  # more share, more credit
    np.testing.assert_array_equal(learner.alpha[2:], 1.0)


def test_belbic_moves_each_alpha_at_most_five_percent_a_cycle():
    """|Δ log αᵢ| ≤ max_log_step = 0.05 per update, however strong the predicted stress or relief."""
    cfg = BelbicConfig()
    c = np.full(N_FEATURES, 10.0)
    for mo, sign in ((1e3, -1.0), (-1e3, 1.0)):  # stress shrinks α, relief grows it, by ×e^∓0.05 only
        after = alpha_from_output(np.ones(N_FEATURES), np.full(N_FEATURES, mo), c, cfg)
        np.testing.assert_allclose(after, math.exp(sign * 0.05), rtol=1e-12)
    learner = Belbic.fresh(cfg)
    police = FakePolice(scores={k: 50.0 * (-1) ** k for k in range(40)})  # a cue at its clip every cycle
    updates = [u for u in feed_belbic(learner, police, range(40), features=c, value=80.0) if u is not None]
    steps = np.array([np.abs(np.log(u["alpha_after"] / u["alpha_before"])) for u in updates])
    assert steps.max() <= 0.05 + 1e-12
    assert np.count_nonzero(np.isclose(steps, 0.05)) > len(steps)  # the cap is what holds them


big = st.one_of(st.just(0.0), st.just(1e300), st.just(-1e300), st.floats(-1e6, 1e6))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(features_st, values_st, big, st.integers(0, 10**6)), min_size=3, max_size=60))
def test_belbic_alpha_stays_finite_and_positive(steps):
    cfg = BelbicConfig()
    learner = Belbic.fresh(cfg)
    police = FakePolice()
    for i, (f, v, score, reports) in enumerate(steps):
        police.scores[i], police.reports[i] = score, reports
        police.cycle = i
        learner.on_decision(DecisionContext(np.asarray(f), 0, v, i))
        learner.on_cycle(police.at(i))
        assert np.all(np.isfinite(learner.alpha))
        assert np.all(learner.alpha >= cfg.alpha_floor) and np.all(learner.alpha <= cfg.alpha_ceiling)
        assert np.all(np.isfinite(learner.G_a)) and np.all(np.isfinite(learner.G_o))
    json.dumps(learner.state(), allow_nan=False)


def test_belbic_state_round_trip_gives_identical_updates():
    rng = np.random.default_rng(5)
    scores = {c: float(100 - c + rng.normal()) for c in range(80)}
    reports = {c: int(rng.poisson(1.0)) for c in range(80)}
    a = Belbic.fresh()
    police = FakePolice(scores, reports)
    feats = rng.uniform(0, 10, (80, N_FEATURES))
    for c in range(40):
        police.cycle = c
        a.on_decision(DecisionContext(feats[c], 0, float(feats[c] @ a.alpha), c))
        a.on_cycle(police.at(c))
    b = Belbic.fresh()
    b.load(json.loads(json.dumps(a.state(), allow_nan=False)))
    for c in range(40, 80):
        police.cycle = c
        ups = []
        for learner in (a, b):
            learner.on_decision(DecisionContext(feats[c], 0, float(feats[c] @ learner.alpha), c))
            ups.append(learner.on_cycle(police.at(c)))
        assert ups[0]["signals"] == ups[1]["signals"]
        np.testing.assert_array_equal(a.alpha, b.alpha)
    np.testing.assert_array_equal(a.G_a, b.G_a)
    np.testing.assert_array_equal(a.G_o, b.G_o)


def test_belbic_next_run_keeps_alpha_and_gains_but_restarts_the_cue():
    a = Belbic.fresh()
    police = FakePolice({c: -float(c * c) for c in range(300)})
    feed_belbic(a, police, range(250, 300), features=[5.0] * N_FEATURES, value=40.0)
    b = Belbic.fresh()
    b.load(a.state())
    police2 = FakePolice({c: 99.0 for c in range(10)})
    out = feed_belbic(b, police2, [3, 4], features=[5.0] * N_FEATURES, value=40.0)
    assert out == [None, None]  # the new run's Ep window starts empty: no seam across runs
    assert b.ep == [99.0, 99.0] and b.Pr == 0.0
    np.testing.assert_array_equal(b.alpha, a.alpha)
    np.testing.assert_array_equal(b.G_a, a.G_a)


def test_make_learner_loads_stored_state():
    from rescue_des.scenario import load_scenario

    scenario = load_scenario(None)
    for method in ("belbic", "prl"):
        stored = {"method": method, "alpha": [2.0, 1, 1, 1, 1, 1, 1, 0.5]}
        learner = make_learner(method, scenario, stored)
        assert learner.method == method
        np.testing.assert_array_equal(learner.alpha, stored["alpha"])
        np.testing.assert_array_equal(make_learner(method, scenario, None).alpha, 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["belbic", "prl"])
def test_a_short_run_learns_and_the_next_run_starts_from_its_alpha(method, tmp_path):
    from rescue_des.engine import run
    from rescue_des.events import CoefficientUpdate
    from rescue_des.police.coefficients import check_method, load_coefficients, save_coefficients
    from rescue_des.scenario import load_scenario

    scenario = load_scenario(None)
    first = run(scenario, seed=1, police=method, cycles=80)
    alphas = {k: v["alpha"] for k, v in first.coefficients["police"].items()}
    learned = {k for k, a in alphas.items() if a != [1.0] * N_FEATURES}
    assert first.coefficient_updates > 0 and learned  # both rules learn within 80 cycles
    store = tmp_path / "alpha.json"
    save_coefficients(store, first.coefficients)
    stored = load_coefficients(store)
    check_method(stored, method, store)
    updates: list[CoefficientUpdate] = []
    run(scenario, seed=1, police=method, cycles=80, coefficients=stored, sinks=[updates.append])
    starts = {}
    for index in alphas:
        own = [u for u in updates if isinstance(u, CoefficientUpdate) and u.police_index == int(index)]
        if own:
            starts[index] = list(own[0].alpha_before)
    # every police that updated started from its stored α, and some of them had learned one
    assert starts and learned & set(starts)
    assert starts == {k: alphas[k] for k in starts}
