"""The engine end to end: determinism, scripts, the baseline, the Python API and `run --json`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rescue_des import load_scenario, run
from rescue_des.engine import Simulation
from rescue_des.errors import ScenarioError
from rescue_des.result import SUMMARY_KEYS

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def default():
    return load_scenario(None)


def test_same_seed_same_event_stream_other_seed_differs(default):
    a = run(default, seed=5, cycles=40)
    b = run(default, seed=5, cycles=40)
    c = run(default, seed=6, cycles=40)
    assert a.digest == b.digest and a.score == b.score and a.event_counts == b.event_counts
    assert c.digest != a.digest


def test_baseline_nobody_responds(default):
    result = run(default, seed=2, cycles=60, responders="none")
    assert result.decisions == 0 and result.messages == 0
    assert result.blocked_roads_end == result.blocked_roads_start > 0
    # fire spreads beyond the fire points when nobody fights it
    assert result.burning_buildings + result.burnt_buildings > default.population.fire_points
    assert result.burning_series[-1] > result.burning_series[0]


def test_score_is_the_legacy_formula(default):
    r = run(default, seed=3, cycles=30, responders="none")
    assert r.score == pytest.approx((r.humans_alive + r.hp_ratio) * np.sqrt(r.building_ratio), rel=1e-5)
    assert 0 <= r.score <= r.humans_alive + 1


def test_script_actions_fire_and_change_the_world(default, tmp_path):
    scen = load_scenario(REPO / "scenarios" / "aftershock.toml")
    sim = Simulation(scen, cycles=210)
    fired = []
    sim.bus.subscribe(lambda e: fired.append(e) if e.kind in ("ScriptFired", "Aftershock", "Ignition") else None)
    sim.run()
    actions = [e.action for e in fired if e.kind == "ScriptFired"]
    assert actions == ["aftershock", "channel_down", "channel_up", "ignite", "set", "block"]
    assert any(e.kind == "Ignition" and e.cause == "script" and e.buildings == (100, 640) for e in fired)
    assert sim.live["police.clear_rate"] == 25.0
    assert sim.comms.up["radio"] is True
    assert sim.roads.block0[[10, 11, 12]].tolist() == sim.city.road_width[[10, 11, 12]].tolist() or np.all(
        sim.roads.cost[[10, 11, 12]] < sim.roads.cost0[[10, 11, 12]]
    )


def test_radio_blackout_refuses_messages(default):
    scen = default.with_changes(script=[{"cycle": 5, "action": "channel_down", "channel": "radio"}])
    sim = Simulation(scen, cycles=12)
    statuses = []
    sim.bus.subscribe(lambda e: statuses.append((e.cycle, e.channel, e.status)) if e.kind == "Message" else None)
    sim.run()
    # agents hear the silence and fall back on voice: no radio message is delivered after cycle 5
    assert not [s for c, ch, s in statuses if c >= 6 and ch == "radio" and s == "delivered"]
    assert any(ch == "voice" for c, ch, s in statuses if c >= 6)
    assert any(s == "delivered" for c, ch, s in statuses if c < 5 and ch == "radio")


def test_script_naming_a_missing_building_is_a_scenario_error(default):
    scen = default.with_changes(script=[{"cycle": 5, "action": "ignite", "buildings": [10**6]}])
    with pytest.raises(ScenarioError, match=r"script\[0\]\.buildings: index 1000000 out of range"):
        Simulation(scen)


def test_cli_run_json_end_to_end(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "rescue_des",
            "run",
            "--cycles",
            "25",
            "--seed",
            "4",
            "--json",
            "--rerun",
            str(tmp_path / "r.rrd"),
            "--mcap",
            str(tmp_path / "r.mcap"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert set(SUMMARY_KEYS) <= set(out)
    assert out["cycles"] == 25 and out["seed"] == 4
    assert out["score"] == pytest.approx(
        (out["humans_alive"] + out["hp_ratio"]) * out["building_ratio"] ** 0.5, rel=1e-5
    )
    assert (tmp_path / "r.rrd").stat().st_size > 0 and (tmp_path / "r.mcap").stat().st_size > 0
    api = run(load_scenario(None), seed=4, cycles=25)
    assert api.digest == out["digest"] and api.score == out["score"]


def test_cli_run_writes_default_recordings(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rescue_des", "run", "--cycles", "5", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "recordings" / "virtual_city-1.rrd").exists()
    assert (tmp_path / "recordings" / "virtual_city-1.mcap").exists()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--responders", "some"], "--responders"),
        (["--police", "random"], "--police"),
        (["--cycles", "0"], "--cycles"),
        (["missing.toml"], "missing.toml"),
    ],
)
def test_cli_run_bad_options_are_one_line_errors(tmp_path, args, needle):
    proc = subprocess.run(
        [sys.executable, "-m", "rescue_des", "run", *args, "--no-record"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr and "Traceback" not in proc.stderr


def test_the_model_never_imports_rerun_or_mcap():
    code = (
        "import sys; from rescue_des.engine import run; from rescue_des.scenario import load_scenario; "
        "run(load_scenario(None), cycles=5); "
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rerun', 'mcap') or m.startswith('rescue_des.record')); "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_path_reward_counts_the_traffic_of_the_horizon_only(default):
    from rescue_des.engine import REWARD_HORIZON_CYCLES

    sim = Simulation(default, cycles=2)
    path = 0
    road = int(sim.prepared.paths.members(path)[0])
    civ = int(np.flatnonzero(sim.is_civilian)[0])
    agent = int(np.flatnonzero(~sim.is_civilian)[0])
    since = 600.0
    horizon = REWARD_HORIZON_CYCLES * sim.dt
    sim.road_walkers[road] = [
        (since - 1, agent + 1),
        (since, agent),
        (since + horizon - 1, civ),
        (since + horizon, agent + 2),
    ]
    reward, parts = sim.path_reward(path, since, frozenset({agent + 3}))
    # one requester, one agent and one civilian inside [since, since + horizon): 1 + 1 + 0.5
    assert parts == {"requesters": 1.0, "agents_passed": 1.0, "civilians_passed": 1.0}
    assert reward == 2.5
