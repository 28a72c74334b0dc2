"""The RL environments: PettingZoo's and Gymnasium's API checks, the same run as ``run``, rewards,
recording, determinism and bad inputs. Short episodes (``cycles``) keep the file near 30 s."""

from __future__ import annotations

import subprocess
import sys
import warnings
from collections import defaultdict

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

import gymnasium as gym
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

from rescue_des import events as ev
from rescue_des import load_scenario, run
from rescue_des.engine import Simulation
from rescue_des.errors import OutputError, ScenarioError
from rescue_des.police.policy import choose
from rescue_des.rl import GYM_ID, ActionError, EpisodeOver, RescueParallelEnv, RescuePoliceEnv, UnknownAgent
from rescue_des.rl.episode import prepare

CYCLES = 40


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(None)


@pytest.fixture(scope="module")
def prepared(scenario):
    return prepare(scenario)


def play(env, seed: int, pick, actions=None):
    """One episode; ``pick(obs, rng)`` chooses for each acting police (or replay ``actions``)."""
    rng = np.random.default_rng(seed)
    obs, infos = env.reset(seed=seed)
    trace, taken = [], []
    step = 0
    while env.agents:
        act = {a: pick(obs[a], rng) for a in env.agents if infos[a]["acting"]} if actions is None else actions[step]
        taken.append(act)
        obs, rew, term, trunc, infos = env.step(act)
        trace.append((obs, rew, term, trunc, infos))
        step += 1
    return taken, trace


def first_rows(env, infos) -> dict[str, int]:
    """Row 0 for each police that must choose (the others need no action)."""
    return {a: 0 for a in env.agents if infos[a]["acting"]}


def uniform(obs, rng) -> int:
    return 0  # row 0 is the best candidate under α = 1


def random_masked(obs, rng) -> int:
    return int(rng.choice(np.flatnonzero(obs["action_mask"])))


# ---- the hook and the boundary ----------------------------------------------------------------
@pytest.mark.slow
def test_the_core_never_imports_the_rl_package():
    code = (
        "import sys; import rescue_des.cli; from rescue_des import run, load_scenario; "
        "run(load_scenario(None), cycles=5); "
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('gymnasium', 'pettingzoo') or m.startswith('rescue_des.rl')); "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.slow
def test_without_the_extra_the_core_runs_and_rl_says_what_to_install():
    code = (
        "import sys; sys.modules['gymnasium'] = None; sys.modules['pettingzoo'] = None\n"
        "from rescue_des import run, load_scenario\n"
        "assert run(load_scenario(None), cycles=5).cycles == 5\n"
        "try:\n    import rescue_des.rl\nexcept ImportError as e:\n    print(e)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "pip install 'rescue_des[rl]'" in proc.stdout


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["greedy", "epsilon_greedy"])
def test_a_chooser_that_does_what_the_policy_does_changes_nothing(scenario, prepared, policy):
    scen = scenario.with_changes(**{"police.policy": policy, "police.epsilon": 0.3})
    plain = Simulation(scen, seed=2, cycles=CYCLES, prepared=prepared).run()

    def same(police, candidates, features, values, reason):
        return choose(values, police.rng, policy, 0.3)
        yield

    sim = Simulation(scen, seed=2, cycles=CYCLES, prepared=prepared)
    for p in sim.police:
        p.chooser = same
    hooked = sim.run()
    assert plain.decisions > 5 and hooked.digest == plain.digest and hooked.score == plain.score


# ---- the API checks -----------------------------------------------------------------------------
@pytest.mark.slow
def test_pettingzoo_parallel_api_test_passes_without_warnings(prepared):
    env = RescueParallelEnv(cycles=30, prepared=prepared)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(env, num_cycles=1000)


@pytest.mark.slow
def test_gymnasium_check_env_passes_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(GYM_ID, cycles=20)
        check_env(env.unwrapped)  # the registered spec: render modes and close are checked too
        env.close()


def test_pettingzoo_parallel_seed_test_passes_with_illegal_action_wrap(prepared):
    # seed_test steps with unmasked samples of the action space: with the default "raise" a
    # masked row is an ActionError, so it needs "wrap" (as Gymnasium's check_env does)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_seed_test(lambda: RescueParallelEnv(cycles=20, illegal_action="wrap", prepared=prepared))
    with pytest.raises(ActionError, match="masked"):
        parallel_seed_test(lambda: RescueParallelEnv(cycles=20, prepared=prepared))


def test_render_mode_follows_gymnasiums_convention(prepared):
    for make in (RescueParallelEnv, RescuePoliceEnv):
        env = make(cycles=20, render_mode=None, prepared=prepared)
        assert env.render_mode is None and env.metadata["render_modes"] == []
        env.reset(seed=1)
        assert env.render() is None
        with pytest.raises(ValueError, match=r"render_mode must be None .* not 'human'.*rerun="):
            make(cycles=20, render_mode="human", prepared=prepared)
    assert gym.make(GYM_ID, cycles=20, render_mode=None).unwrapped.render_mode is None
    with pytest.warns(UserWarning, match="render_modes"), pytest.raises(ValueError, match="not 'human'"):
        gym.make(GYM_ID, cycles=20, render_mode="human")  # gymnasium warns, then the env refuses


# ---- the same simulation as run -----------------------------------------------------------------
def test_a_uniform_episode_is_run_police_uniform_event_for_event(scenario, prepared):
    env = RescueParallelEnv(scenario, cycles=CYCLES, prepared=prepared)
    taken, trace = play(env, 3, uniform)
    plain = run(scenario, seed=3, cycles=CYCLES, police="uniform")
    assert env.result.digest == plain.digest and env.result.score == plain.score
    assert sum(len(a) for a in taken) == plain.decisions == len(trace)  # one police per step here
    assert all(all(t) for *_, t, _, _ in trace[-1:]) and not env.agents


def test_the_gymnasium_env_with_uniform_others_is_the_same_run(scenario, prepared):
    env = RescuePoliceEnv(scenario, police=4, cycles=CYCLES, prepared=prepared)
    assert env.reset(seed=3)[1]["acting"]
    mine = []
    env.episode.sim.bus.subscribe(
        lambda e: mine.append(e) if isinstance(e, ev.Decision) and e.police_index == 4 else None
    )
    steps, done = 0, False
    while not done:
        _, _, done, truncated, _ = env.step(0)
        steps += 1
        assert not truncated
    assert env.result.digest == run(scenario, seed=3, cycles=CYCLES, police="uniform").digest
    assert steps == len(mine) > 1


@pytest.mark.slow
def test_random_episodes_run_to_the_end_and_replay_exactly(prepared):
    env = RescueParallelEnv(cycles=CYCLES, reward="both", prepared=prepared)
    taken, first = play(env, 11, random_masked)
    digest = env.result.digest
    _, again = play(env, 11, None, actions=taken)
    assert env.result.digest == digest
    for (o1, r1, t1, _, i1), (o2, r2, t2, _, i2) in zip(first, again, strict=True):
        assert r1 == r2 and t1 == t2 and i1 == i2
        assert all(np.array_equal(o1[a][k], o2[a][k]) for a in o1 for k in o1[a])
    play(env, 11, uniform)
    assert env.result.digest != digest  # the actions matter
    play(env, 12, random_masked)
    assert env.result.digest != digest


def test_reset_without_a_seed_follows_the_last_seeded_reset(prepared):
    env = RescueParallelEnv(cycles=10, prepared=prepared)
    env.reset(seed=5)
    env.reset()
    a = env.episode.sim.seed
    env.reset(seed=5)
    env.reset()
    assert env.episode.sim.seed == a != 5


# ---- what a step says ---------------------------------------------------------------------------
def test_infos_name_the_decision_the_engine_records(prepared):
    env = RescueParallelEnv(cycles=CYCLES, reward="both", prepared=prepared)
    rng = np.random.default_rng(0)
    obs, infos = env.reset(seed=4)
    decisions: list[ev.Decision] = []
    env.episode.sim.bus.subscribe(lambda e: decisions.append(e) if isinstance(e, ev.Decision) else None)
    n = 0
    while env.agents:
        acting = [a for a in env.agents if infos[a]["acting"]]
        assert len(acting) == 1  # police choose one at a time
        agent = acting[0]
        o = obs[agent]
        n_cand = int(o["action_mask"].sum())
        assert n_cand == min(len(infos[agent]["candidates"]), env.limit) > 0
        assert not o["features"][n_cand:].any() and np.all(np.diff(o["features"][:n_cand].sum(axis=1)) <= 1e-4)
        for other in env.agents:
            if other != agent:
                assert not obs[other]["action_mask"].any() and not infos[other]["acting"]
        row = random_masked(o, rng)
        obs, rew, _, _, infos = env.step({agent: row})
        d = decisions[n]
        n += 1
        assert d.police_index == int(agent.split("_")[1]) and d.chosen_path == infos[agent]["chosen_path"]
        assert d.value == pytest.approx(infos[agent]["chosen_value"]) and d.alpha == (1.0,) * 8
        assert infos[agent]["chosen_value"] == pytest.approx(float(o["features"][row].sum()), abs=1e-3)
        for a in rew:
            assert rew[a] == pytest.approx(infos[a]["reward_prl"] + infos[a]["reward_score"])
            assert infos[a]["score"] == env.episode.score()


def test_score_rewards_add_up_to_the_score_change_and_prl_rewards_to_the_engines(scenario, prepared):
    env = RescueParallelEnv(scenario, cycles=90, reward="prl", prepared=prepared)
    infos = env.reset(seed=6)[1]
    start = infos["police_0"]["score"]
    score_sum, prl_sum, got = 0.0, defaultdict(float), defaultdict(float)
    while env.agents:
        _, rew, _, _, infos = env.step(first_rows(env, infos))
        score_sum += infos["police_0"]["reward_score"]
        for a, r in rew.items():
            got[a] += r
            prl_sum[a] += infos[a]["reward_prl"]
    sim = env.episode.sim
    assert score_sum == pytest.approx(sim.sampler.samples[-1].score - start)
    expected = defaultdict(float)
    for t, police, path, requesters in sim.rewards.cleared_log:
        expected[f"police_{police}"] += sim.rewards.path_reward(
            path, t, frozenset(range(requesters)), sim.police[police].h
        )[0]
    assert sum(expected.values()) > 0
    assert dict(got) == pytest.approx(dict(prl_sum))
    assert dict(got) == pytest.approx({a: expected.get(a, 0.0) for a in got})


def test_a_police_that_dies_is_terminated_once_and_leaves(prepared):
    env = RescueParallelEnv(cycles=CYCLES, prepared=prepared)
    infos = env.reset(seed=2)[1]
    sim = env.episode.sim
    sim.world.alive[sim.police[3].h] = False  # as the damage process would
    obs, _, term, _, infos = env.step(first_rows(env, infos))
    assert term["police_3"] and "police_3" in obs and "police_3" not in env.agents and len(env.agents) == 9
    seen = []
    while env.agents:
        obs, _, _, _, infos = env.step(first_rows(env, infos))
        seen.extend(obs)
    assert "police_3" not in seen


def test_some_police_as_agents_and_the_others_by_a_given_policy(prepared):
    asked = []

    def nearest(obs) -> int:  # the other police: the nearest of the candidates
        asked.append(1)
        rows = np.flatnonzero(obs["action_mask"])
        return int(rows[np.argmax(obs["features"][rows, 0])])

    env = RescueParallelEnv(cycles=CYCLES, police=[0, 5], others=nearest, prepared=prepared)
    assert env.possible_agents == ["police_0", "police_5"]
    play(env, 1, random_masked)
    assert asked and env.result.decisions > len(asked)
    gym_env = RescuePoliceEnv(police=2, others="prl", cycles=CYCLES, prepared=prepared)
    gym_env.reset(seed=1)
    done = False
    while not done:  # the last candidate each time
        done = gym_env.step(int(np.flatnonzero(gym_env.action_masks())[-1]))[2]
    assert gym_env.result.coefficient_updates > 0  # the other police learned with PRL


# ---- recording ------------------------------------------------------------------------------------
def test_every_step_is_recorded_as_a_decision(tmp_path, prepared):
    from rescue_des import analysis

    env = RescueParallelEnv(
        cycles=CYCLES, prepared=prepared, mcap=tmp_path / "ep{episode}-{seed}.mcap", rerun=tmp_path / "ep{episode}.rrd"
    )
    taken, trace = play(env, 7, random_masked)
    rec = analysis.load(tmp_path / "ep0-7.mcap")
    assert rec.complete and rec.decisions.num_rows == len(trace) == env.result.decisions
    chosen = [info[a]["chosen_path"] for (_, _, _, _, info), act in zip(trace, taken, strict=True) for a in act]
    assert rec.decisions.column("chosen_path").to_pylist() == chosen
    assert (tmp_path / "ep0.rrd").stat().st_size > 0
    plain = RescueParallelEnv(cycles=CYCLES, prepared=prepared)
    play(plain, 7, None, taken)
    assert plain.result.digest == env.result.digest  # the sinks only watch


# ---- bad inputs -------------------------------------------------------------------------------------
def test_bad_arguments_are_clear_errors(tmp_path, prepared):
    with pytest.raises(ScenarioError, match=r"nope\.toml"):
        RescueParallelEnv(tmp_path / "nope.toml")
    with pytest.raises(ValueError, match="reward must be one of 'prl', 'score', 'both'"):
        RescueParallelEnv(reward="money", prepared=prepared)
    with pytest.raises(ValueError, match="cycles must be an integer above"):
        RescuePoliceEnv(cycles=2, prepared=prepared)
    with pytest.raises(ValueError, match=r"police must be an index in 0\.\.9"):
        RescuePoliceEnv(police=10, prepared=prepared)
    with pytest.raises(ValueError, match="police must be distinct indices"):
        RescueParallelEnv(police=[1, 1], prepared=prepared)
    with pytest.raises(ValueError, match="others must be one of"):
        RescueParallelEnv(others="none", prepared=prepared)
    with pytest.raises(ValueError, match="max_candidates"):
        RescueParallelEnv(max_candidates=0, prepared=prepared)
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        RescueParallelEnv(cycles=10, prepared=prepared).reset(seed=-1)


def test_bad_actions_are_clear_errors(prepared):
    env = RescueParallelEnv(cycles=CYCLES, prepared=prepared)
    with pytest.raises(EpisodeOver, match="reset"):
        env.step({})
    obs, infos = env.reset(seed=1)
    agent = next(a for a in env.agents if infos[a]["acting"])
    steps = 0
    while obs[agent]["action_mask"].all():  # on to a decision with fewer candidates than rows
        obs, _, _, _, infos = env.step({agent: 0})
        agent = next(a for a in env.agents if infos[a]["acting"])
        steps += 1
    n = int(obs[agent]["action_mask"].sum())
    for bad, message in [
        (-1, "outside the action space 0..31"),
        (32, "outside the action space"),
        (2.5, "must be an integer row"),
        ("0", "must be an integer row"),
        (True, "must be an integer row"),
        (n, f"row {n}, masked: it has {n} candidate"),
    ]:
        with pytest.raises(ActionError, match=message):
            env.step({agent: bad})
    with pytest.raises(ActionError, match="must choose a path in this step"):
        env.step({})
    with pytest.raises(ActionError, match="no such agent 'police_99'"):
        env.step({agent: 0, "police_99": 0})
    first = infos[agent]["candidates"][0]
    infos = env.step({agent: np.int64(0)})[4]  # nothing above moved the simulation
    assert infos[agent]["chosen_path"] == first and not infos[agent]["illegal_action"]
    wrap = RescueParallelEnv(cycles=CYCLES, illegal_action="wrap", prepared=prepared)
    infos = wrap.reset(seed=1)[1]
    for _ in range(steps):
        infos = wrap.step(first_rows(wrap, infos))[4]
    infos = wrap.step({agent: n})[4]  # row n wraps to row 0
    assert infos[agent]["illegal_action"] and infos[agent]["chosen_path"] == first
    while env.agents:
        infos = env.step(first_rows(env, infos))[4]
    with pytest.raises(EpisodeOver, match="over"):
        env.step({})
    single = RescuePoliceEnv(cycles=CYCLES, illegal_action="raise", max_candidates=200, prepared=prepared)
    mask = single.reset(seed=1)[0]["action_mask"]
    assert not mask.all()
    with pytest.raises(ActionError, match="masked"):
        single.step(int(mask.sum()))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"mcap": "out/ep{foo}.mcap"},
            r"mcap='out/ep\{foo\}\.mcap' has an unknown field \{foo\}; .* only \{episode\} and \{seed\}",
        ),
        ({"mcap": "ep{}.mcap"}, r"mcap='ep\{\}\.mcap' has a positional field"),
        ({"mcap": "ep{0}.mcap"}, r"mcap=.* has an unknown field \{0\}"),
        ({"mcap": "ep{.mcap"}, r"mcap='ep\{\.mcap' is not a valid path template"),
        ({"mcap": "ep}.mcap"}, r"mcap=.* is not a valid path template"),
        ({"mcap": "ep{seed:s}.mcap"}, r"mcap=.* are integers"),
        ({"mcap": "ep{episode}.rrd"}, r"mcap=.*: expected a file name ending in \.mcap"),
        ({"mcap": 3}, r"mcap must be a path"),
        ({"rerun": "{episode[0]}.rrd"}, r"rerun='\{episode\[0\]\}\.rrd' has an unknown field \{episode\[0\]\}"),
        ({"rerun": "{episode.real}.rrd"}, r"rerun=.* has an unknown field"),
        ({"rerun": "ep{seed}.mcap"}, r"rerun=.*: expected a file name ending in \.rrd"),
    ],
)
def test_recording_templates_are_checked_when_the_env_is_made(prepared, kwargs, message):
    for make in (RescueParallelEnv, RescuePoliceEnv):
        with pytest.raises(ValueError, match=message):
            make(cycles=20, prepared=prepared, **kwargs)


def test_a_good_recording_template_is_filled_in_and_an_unwritable_one_is_an_output_error(tmp_path, prepared):
    from rescue_des.rl.episode import recording_paths

    env = RescueParallelEnv(cycles=20, prepared=prepared, mcap=tmp_path / "ep{episode:03d}-{seed}-{{x}}.MCAP")
    assert recording_paths(*env.recording, 4, 7) == (None, str(tmp_path / "ep004-7-{x}.MCAP"))
    (tmp_path / "file").write_text("")
    env = RescuePoliceEnv(cycles=20, prepared=prepared, rerun=tmp_path / "file" / "ep{episode}.rrd")
    with pytest.raises(OutputError, match=r"file: rerun: is a file, expected a folder"):
        env.reset(seed=1)


def test_numpy_integers_are_integers_and_max_candidates_is_bounded(prepared):
    env = RescuePoliceEnv(police=np.int64(1), cycles=np.int64(20), max_candidates=np.int32(8), prepared=prepared)
    assert (env.police, env.cycles, env.limit) == (1, 20, 8)
    assert all(type(v) is int for v in (env.police, env.cycles, env.limit))
    assert env.action_space.n == 8 and env.observation_space["features"].shape == (8, 8)
    assert env.reset(seed=np.uint32(1))[1]["acting"]
    par = RescueParallelEnv(police=np.arange(2, 4), cycles=np.int16(20), max_candidates=np.int64(8), prepared=prepared)
    assert par.possible_agents == ["police_2", "police_3"] and par.limit == 8
    for bad in (np.bool_(True), True, 1.0):
        with pytest.raises(ValueError, match=r"police must be an index in 0\.\.9"):
            RescuePoliceEnv(police=bad, prepared=prepared)
    RescuePoliceEnv(cycles=20, max_candidates=10_000, prepared=prepared)
    for bad in (10_001, 10**8, np.int64(10**8)):
        with pytest.raises(ValueError, match=r"max_candidates must be an integer in 1\.\.10000 .* not .*1000"):
            RescueParallelEnv(cycles=20, max_candidates=bad, prepared=prepared)


@pytest.mark.parametrize(
    ("police", "message"),
    [
        ([1.9], r"item 0 is 1\.9 \(float\), not an integer"),
        ("12", r"not '12' \(str\)"),
        (3, r"not 3 \(int\)"),
        (["a"], r"item 0 is 'a' \(str\), not an integer"),
        ([True], r"item 0 is True \(bool\), not an integer"),
        ({1, 2}, r"not \{1, 2\} \(set\)"),
        ([0, 10], r"item 1 is 10, out of range"),
        ([-1], r"item 0 is -1, out of range"),
        ([], r"not an empty list"),
        ([2, 1, 2], r"not \[2, 1, 2\]: 2 more than once"),
        (np.array([[1, 2]]), r"not array"),
    ],
)
def test_the_parallel_envs_police_must_be_a_sequence_of_distinct_indices(prepared, police, message):
    with pytest.raises(ValueError, match=r"police must be distinct indices in 0\.\.9 .*" + message):
        RescueParallelEnv(cycles=20, police=police, prepared=prepared)


def test_the_spaces_of_an_unknown_agent_are_a_clear_key_error(prepared):
    env = RescueParallelEnv(cycles=20, police=[0, 5], prepared=prepared)
    assert env.observation_space("police_5") is env.observation_space("police_5")
    for space in (env.observation_space, env.action_space):
        for agent in ("police_99", "police_1", "nobody", ["unhashable"]):
            with pytest.raises(UnknownAgent, match=r"^no such agent .*; the agents are police_0, police_5$") as got:
                space(agent)
            assert isinstance(got.value, KeyError)  # what PettingZoo's default (a dict lookup) raises
