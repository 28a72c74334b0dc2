"""The police decision itself (docs/model.md, Police): the largest V = Σ αᵢ c_ik wins, ε-greedy explores at its
rate, free police serve requests first, and a learner is paid what the engine counts.

On the tiny city of ``conftest`` one police stands at node 4 (the centre). Its belief knows two
blocked roads: road 5 (3–4, beside it, and beside the refuge whose entrance is node 4) and road
13 (9–10, the far end of the bent lane 2–9–10), where it also knows a locked ambulance. Near and
refuge-side, path(5) wins under α = 1; the lane wins as soon as the ambulance count dominates.
"""

from __future__ import annotations

import numpy as np
import pytest

from rescue_des.engine import Simulation
from rescue_des.events import CoefficientUpdate, Decision
from rescue_des.police.policy import choose, values
from rescue_des.scenario import Scenario
from rescue_des.world import AMBULANCE_TEAM
from tests.test_agents import calm, tiny

NEAR_ROAD, LANE_ROAD = 5, 13


def police_with_belief(free: bool = False, **changes):
    """A simulation before any agent acts, and its one police with the hand-built belief."""
    prepared = tiny(police_forces=[4])
    sim = Simulation(calm(**changes), seed=3, cycles=5, prepared=prepared, police="fixed")
    (police,) = sim.police
    if free:
        police.partition = -1
    b = police.belief
    b.learn_roads(np.array([NEAR_ROAD, LANE_ROAD]), np.array([False, False]), 0.0)
    b.learn_roads(np.setdiff1d(np.arange(prepared.city.n_roads), [NEAR_ROAD, LANE_ROAD]), np.array([True] * 12), 0.0)
    b.locked[99] = (LANE_ROAD, AMBULANCE_TEAM, 0.0)  # an ambulance the police heard of, stuck on the lane
    return sim, police, prepared.paths.road_path


def decide(police) -> int | None:
    """Drive the police's decision generator to its end (a decision takes no simulated time)."""
    gen = police.decide()
    try:
        while True:
            next(gen)
    except StopIteration as stop:
        return stop.value


@pytest.mark.parametrize(
    ("alpha", "road"),
    [
        ((1, 1, 1, 1, 1, 1, 1, 1), NEAR_ROAD),  # near (self 8.8) and at the refuge (10) beats 5 + 5 + 5
        ((0, 0, 0, 1, 0, 0, 0, 0), LANE_ROAD),  # only the locked ambulance counts
        ((0.2, 0.2, 0.2, 5, 0.2, 0.2, 0.2, 0.2), LANE_ROAD),
        ((1, 0, 0, 0, 0, 0, 0, 0), NEAR_ROAD),  # only nearness to itself
    ],
)
def test_police_take_the_candidate_of_largest_value(alpha, road) -> None:
    sim, police, road_path = police_with_belief()
    police.learner.alpha = np.asarray(alpha, float)
    rec = []
    sim.bus.subscribe(lambda e: rec.append(e) if isinstance(e, Decision) else None)
    chosen = decide(police)
    assert chosen == int(road_path[road])
    (decision,) = rec
    # the event shows the candidates with their features; the chosen one has the largest Σ α c
    v = values(np.asarray(decision.features), np.asarray(alpha, float))
    assert decision.chosen_path == chosen and decision.candidates[int(np.argmax(v))] == chosen
    assert decision.value == pytest.approx(max(v), abs=1e-3)
    assert set(decision.candidates) == {int(road_path[NEAR_ROAD]), int(road_path[LANE_ROAD])}


def test_epsilon_greedy_explores_at_its_rate() -> None:
    epsilon, trials = 0.3, 3000
    _sim, police, road_path = police_with_belief(**{"police.policy": "epsilon_greedy", "police.epsilon": epsilon})
    police.learner.alpha = np.ones(8)
    greedy = int(road_path[NEAR_ROAD])
    other = sum(decide(police) != greedy for _ in range(trials)) / trials
    # a uniform draw among the two candidates (itself included) with probability ε
    expected = epsilon * (1 - 1 / 2)
    assert abs(other - expected) < 4 * np.sqrt(expected * (1 - expected) / trials)
    assert other > 0.05


def test_greedy_never_explores() -> None:
    _sim, police, road_path = police_with_belief(**{"police.epsilon": 0.9})  # policy stays greedy
    police.learner.alpha = np.ones(8)
    assert {decide(police) for _ in range(200)} == {int(road_path[NEAR_ROAD])}


def test_free_police_take_requested_paths_first() -> None:
    for free in (False, True):
        _sim, police, road_path = police_with_belief(free=free)
        police.learner.alpha = np.ones(8)
        del police.belief.locked[99]
        police.belief.add_request(LANE_ROAD, 98)
        # the request adds 5 to the lane: path(5) still wins on value, unless the police is free
        expected = LANE_ROAD if free else NEAR_ROAD
        assert decide(police) == int(road_path[expected]), f"free={free}"


def test_reward_handed_to_the_learner_is_the_paths_reward_as_the_engine_counts_it() -> None:
    """PRL runs on the default city; every reward its learner is handed is checked against the
    engine's own count of that path (recomputed after the run from who passed when) and against
    the signals of the ``CoefficientUpdate`` it produced."""
    sim = Simulation(calm(**{"disaster.intensity": 1.0}), seed=2, cycles=120, police="prl")
    handed = []
    for police in sim.police:
        learner = police.learner
        original = learner.on_reward

        def spy(ctx, _original=original):
            handed.append((ctx.police, ctx.path, ctx.reward, dict(ctx.parts)))
            return _original(ctx)

        learner.on_reward = spy
    updates = []
    sim.bus.subscribe(lambda e: updates.append(e) if isinstance(e, CoefficientUpdate) else None)
    sim.run()
    assert len(handed) == len(sim.rewards.cleared_log) > 5  # every opened path is paid once
    clears: dict[tuple[int, int], list[tuple[float, int]]] = {}
    for t_clear, index, path, n_requesters in sim.rewards.cleared_log:
        clears.setdefault((index, path), []).append((t_clear, n_requesters))
    for index, path, reward, parts in handed:
        t_clear, n_requesters = clears[(index, path)].pop(0)
        opener = sim.police[index].h
        again, again_parts = sim.rewards.path_reward(path, t_clear, frozenset(range(n_requesters)), opener)
        assert (reward, parts) == (pytest.approx(again), again_parts)
        assert reward == pytest.approx(parts["requesters"] + parts["agents_passed"] + 0.5 * parts["civilians_passed"])
    paid = [h for h in handed if h[2] > 0]
    assert len(paid) > 0
    # each positive reward became one update, in the order it was handed, carrying that reward
    for update, (index, _path, reward, parts) in zip(updates, paid, strict=True):
        assert update.police_index == index and update.signals["reward"] == pytest.approx(reward)
        assert {k: update.signals[k] for k in parts} == pytest.approx(parts)


def test_clairvoyant_police_decide_on_the_true_state_and_keep_their_belief() -> None:
    """``[police] knowledge = "truth"``: the candidates and features come from the world, not the
    belief. The belief says road 5 (beside the police) is blocked, the world says it is open and
    only the lane is blocked: α = 1 takes path(5) on the belief and the lane on the truth, and
    the police's own belief is left as it was."""
    for knowledge, expected in (("belief", NEAR_ROAD), ("truth", LANE_ROAD)):
        sim, police, road_path = police_with_belief(**{"police.knowledge": knowledge})
        sim.world.roads.set_blocks(np.where(np.arange(sim.city.n_roads) == LANE_ROAD, sim.city.road_width, 0.0))
        sim.world.roads_changed()
        police.learner.alpha = np.ones(8)
        before = police.belief.passable.copy()
        assert decide(police) == int(road_path[expected]), knowledge
        assert np.array_equal(police.belief.passable, before) and police.belief.passable[NEAR_ROAD] == 0


def test_true_belief_is_the_world_now() -> None:
    """After 40 cycles of the default city with every responder: the true belief's roads, fires,
    dead and people needing an ambulance are the world's (the last by the scalar rule agents
    use when they look), and its requests are the heard belief's."""
    sim = Simulation(Scenario(), seed=1, cycles=40)
    sim.run()
    heard = sim.police[0].belief
    truth = sim.population.true_belief(heard)
    assert np.array_equal(truth.passable, sim.world.passable_now().astype(float))
    assert np.array_equal(truth.fieryness, sim.world.fire_state.fieryness)
    assert truth.dead == set(np.flatnonzero(~sim.world.alive).tolist())
    h = sim.humans
    by_rule = {
        p
        for p in range(h.n)
        if sim.world.alive[p]
        and h.building[p] >= 0
        and h.carried_by[p] < 0
        and (h.buried[p] > 0 or sim.world.waits_for_ambulance(p))
    }
    assert set(truth.buried) == by_rule and len(by_rule) > 0
    assert all(truth.buried[p][0] == h.building[p] for p in by_rule)
    assert truth.requests is heard.requests and truth.locked is heard.locked


@pytest.mark.slow
def test_one_choice_bench_forces_one_decision_and_nothing_else(tmp_path):
    """``bench/one_choice.py``: the chooser hook alone leaves a uniform run as it was (the script
    stops if not), and forcing one decision to its runner-up changes the run."""
    import subprocess
    import sys
    from pathlib import Path

    bench = Path(__file__).resolve().parents[1] / "bench"
    sys.path.insert(0, str(bench))
    try:
        from one_choice import forced_run
    finally:
        sys.path.remove(str(bench))
    scenario = tmp_path / "small.toml"
    scenario.write_text(
        'name = "small"\n[run]\ncycles = 60\n[map.generate]\nbuildings = 300\n[population]\ncivilians = 20\n'
    )
    from rescue_des import run
    from rescue_des.city.load import scenario_at

    plain = run(scenario_at(scenario), seed=1, police="uniform")
    assert forced_run(str(scenario), 1, -1)["digest"] == plain.digest
    assert forced_run(str(scenario), 1, 0)["digest"] != plain.digest  # the first decision has a runner-up here
    out = subprocess.run(
        [sys.executable, str(bench / "one_choice.py"), str(scenario), "--seeds", "1", "--decisions", "3", "--jobs", "1"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "| 1 |" in out.stdout and "all: 3 forced runs" in out.stdout


def test_a_path_the_police_opened_itself_is_its_cleared_path_when_news_says_it_is_open() -> None:
    """News that the target is open from end to end (``worthless``) ends the police's walk; when
    it opened some of the path itself, the path is its cleared path, with its reward (it got
    none when a message happened to arrive before it had walked to the path's end)."""
    from rescue_des import events as ev
    from rescue_des.agents import police as police_module
    from rescue_des.scenario import load_scenario

    sim = Simulation(load_scenario(None), seed=1, cycles=200, responders="all")
    cleared_by: list[tuple[int, int]] = []
    sim.bus.subscribe(lambda e: cleared_by.append((e.agent, e.road)) if isinstance(e, ev.RoadCleared) else None)
    seen = {"own, news ended it": 0, "own, uncredited": 0}
    original = police_module.PoliceForce.work_on

    def work_on(self, path):
        roads = set(sim.prepared.paths.members(path).tolist())
        k, credited = len(cleared_by), self.cleared_paths
        yield from original(self, path)
        mine = {r for a, r in cleared_by[k:] if a == self.h and r in roads}
        if mine and self.worthless and sim.world.roads.cost[list(roads)].max() <= 0:
            seen["own, news ended it" if self.cleared_paths > credited else "own, uncredited"] += 1

    police_module.PoliceForce.work_on = work_on
    try:
        sim.run()
    finally:
        police_module.PoliceForce.work_on = original
    assert seen["own, news ended it"] > 0 and seen["own, uncredited"] == 0


@pytest.mark.slow
def test_a_path_the_police_found_open_is_not_its_cleared_path() -> None:
    """A police credited (and PRL paid) every path it walked to the end, even one that was open
    already or opened by others: a path counts as cleared, with its reward, only when it cleared
    some of it itself."""
    from rescue_des import events as ev
    from rescue_des.agents import police as police_module
    from rescue_des.scenario import load_scenario

    sim = Simulation(load_scenario(None), seed=5, cycles=300, responders="all")
    cleared_by: list[tuple[int, int, float]] = []
    sim.bus.subscribe(
        lambda e: cleared_by.append((e.agent, e.road, e.cleared_m2)) if isinstance(e, ev.RoadCleared) else None
    )
    outcomes = {"opened, credited": 0, "opened nothing, credited": 0, "opened nothing": 0}
    original = police_module.PoliceForce.work_on

    def work_on(self, path):
        roads = set(sim.prepared.paths.members(path).tolist())
        k, credited = len(cleared_by), self.cleared_paths
        yield from original(self, path)
        # its own work on the path (another police may finish a road they both cleared)
        opened = any(a == self.h and r in roads and done > 0 for a, r, done in cleared_by[k:])
        paid = self.cleared_paths > credited
        if opened and paid:
            outcomes["opened, credited"] += 1
        elif not opened:
            outcomes["opened nothing, credited" if paid else "opened nothing"] += 1

    police_module.PoliceForce.work_on = work_on
    try:
        sim.run()
    finally:
        police_module.PoliceForce.work_on = original
    assert outcomes["opened, credited"] > 0 and outcomes["opened nothing"] > 0
    assert outcomes["opened nothing, credited"] == 0
    assert len(sim.rewards.cleared_log) == sum(p.cleared_paths for p in sim.police)


def test_ties_go_to_the_first_candidate():
    """Candidates come in path order, so a tie goes to the lowest path index (``police/policy.py``;
    the sensitivity analysis relies on it)."""
    rng = np.random.default_rng(0)
    assert choose(np.array([1.0, 3.0, 2.0, 3.0]), rng) == 1
    assert choose(np.array([5.0, 5.0, 5.0]), rng) == 0
    assert choose(np.array([0.0, 2.0, 2.0]), rng, "epsilon_greedy", 0.0) == 1  # ε = 0 never explores
