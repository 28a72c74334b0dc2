"""The engine end to end: determinism, scripts, the baseline, the Python API and `run --json`."""

from __future__ import annotations

import dataclasses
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
from rescue_des.scenario import parse_scenario
from tests.conftest import assert_one_line_error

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


#: RCRS score config: the share of a building's area that counts as saved, by fieryness 0-8
SAVED_BY_FIERYNESS = [1.0, 0.66, 0.33, 0.0, 0.90, 0.75, 0.50, 0.25, 0.0]


def legacy_score_of(sim: Simulation) -> float:
    """The papers' (P + S/S0) * sqrt(B/B0) from the world at the end of a run, computed here on
    its own: S0 = 10000 HP per counted human at the start, B0 = the whole floor area."""
    counted = sim.world.is_civilian if sim.scenario.disaster.civilians_only_score else np.ones(sim.humans.n, bool)
    alive = sim.world.alive & counted
    hp = np.clip(sim.world.damage.hp, 0, None)
    area = sim.city.building_total_area
    saved = np.array(SAVED_BY_FIERYNESS)[sim.world.fire_state.fieryness]
    return (alive.sum() + hp[alive].sum() / (10_000 * counted.sum())) * np.sqrt((area * saved).sum() / area.sum())


@pytest.mark.parametrize("civilians_only", [False, True])
def test_score_is_the_legacy_formula(default, civilians_only):
    scen = default.with_changes(**{"disaster.civilians_only_score": civilians_only})
    sim = Simulation(scen, seed=3, cycles=60, responders="none")
    r = sim.run()
    assert r.building_ratio < 1 and r.civilians_alive < r.humans_alive  # fires burn (B < B0); the counts differ
    assert r.score == pytest.approx(legacy_score_of(sim), abs=1e-6)  # the result rounds to 6 decimals
    assert (r.humans_alive if not civilians_only else r.civilians_alive) <= r.score


def test_script_actions_fire_and_change_the_world(default, tmp_path):
    scen = load_scenario(REPO / "scenarios" / "aftershock.toml")
    sim = Simulation(scen, cycles=210)
    fired, at_block = [], {}
    blocked = [10, 11, 12]

    def watch(e) -> None:
        if e.kind in ("ScriptFired", "Aftershock", "Ignition"):
            fired.append(e)
        if e.kind == "ScriptFired" and e.action == "block":  # the world as the script left it
            at_block["block"] = sim.world.roads.block[blocked].copy()
            at_block["length"] = sim.world.roads.blocked_length[blocked].copy()

    sim.bus.subscribe(watch)
    sim.run()
    actions = [e.action for e in fired if e.kind == "ScriptFired"]
    assert actions == ["aftershock", "channel_down", "channel_up", "ignite", "set", "block"]
    assert any(e.kind == "Ignition" and e.cause == "script" and e.buildings == (100, 640) for e in fired)
    assert sim.live["police.clear_rate"] == 25.0
    assert sim.comms.up["radio"] is True
    # `block` without a width fills each road from side to side over its whole length
    np.testing.assert_array_equal(at_block["block"], sim.city.road_width[blocked])
    np.testing.assert_array_equal(at_block["length"], sim.world.roads.length[blocked])


def test_an_ignition_names_only_the_buildings_set_alight(default):
    """A scripted or random ignition of a burnt-out building sets nothing alight (``fire.ignite``),
    so the Ignition event leaves it out, and one with nothing left to light is not emitted."""
    sim = Simulation(default.with_changes(**{"disaster.intensity": 0.0}), cycles=5)
    events = []
    sim.bus.subscribe(lambda e: events.append(e) if e.kind == "Ignition" else None)
    sim.env.run(until=2.5 * sim.dt)
    spent, fresh = (
        int(b) for b in np.flatnonzero(~sim.world.non_flammable & (sim.world.fire_state.fieryness == 0))[:2]
    )
    sim.world.fire_state = dataclasses.replace(
        sim.world.fire_state, fuel=np.where(np.arange(sim.city.n_buildings) == spent, 0.0, sim.world.fire_state.fuel)
    )
    events.clear()
    sim.physics.ignite(np.array([spent, fresh]), "script")
    sim.physics.ignite(np.array([spent]), "script")
    assert [e.buildings for e in events] == [(fresh,)]
    assert sim.world.fire_state.energy[spent] == 0.0 and sim.world.fire_state.energy[fresh] > 0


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


def test_cli_run_json_end_to_end(cli, tmp_path):
    res = cli("run", "--cycles", "25", "--seed", "4", "--json", "--rerun", "r.rrd", "--mcap", "r.mcap")
    assert res.code == 0, res.err
    out = json.loads(res.out)
    assert set(SUMMARY_KEYS) <= set(out)
    assert out["cycles"] == 25 and out["seed"] == 4
    sim = Simulation(load_scenario(None), seed=4, cycles=25)
    api = sim.run()
    assert api.digest == out["digest"] and api.score == out["score"]
    assert out["score"] == pytest.approx(legacy_score_of(sim), abs=1e-6)
    assert (tmp_path / "r.rrd").stat().st_size > 0 and (tmp_path / "r.mcap").stat().st_size > 0


def test_cli_run_writes_default_recordings_named_by_police_and_responders(cli, tmp_path):
    for args in ([], ["--police", "expert"], ["--responders", "none"]):
        assert cli("run", "--cycles", "5", "--json", *args).code == 0
    names = sorted(p.name for p in (tmp_path / "recordings").iterdir())
    stems = ["virtual_city-1-expert", "virtual_city-1-nobody", "virtual_city-1-uniform"]
    assert names == sorted(f"{s}.{ext}" for s in stems for ext in ("mcap", "rrd"))  # none overwrote another


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--responders", "some"], "--responders"),
        (["--police", "random"], "--police"),
        (["--cycles", "0"], "--cycles"),
        (["missing.toml"], "missing.toml"),
    ],
)
def test_cli_run_bad_options_are_one_line_errors(cli, args, needle):
    assert_one_line_error(cli("run", *args, "--no-record"), needle)


@pytest.mark.slow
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
    civ = int(np.flatnonzero(sim.world.is_civilian)[0])
    agent = int(np.flatnonzero(~sim.world.is_civilian)[0])
    since = 600.0
    horizon = REWARD_HORIZON_CYCLES * sim.dt
    opener = agent + 4  # the police that opened the path: walking back through it is not its traffic
    sim.world.road_walkers[road] = [
        (since - 1, agent + 1),
        (since, agent),
        (since + 1, opener),
        (since + horizon - 1, civ),
        (since + horizon, agent + 2),
    ]
    reward, parts = sim.rewards.path_reward(path, since, frozenset({agent + 3}), opener)
    # one requester, one agent and one civilian inside [since, since + horizon): 1 + 1 + 0.5
    assert parts == {"requesters": 1.0, "agents_passed": 1.0, "civilians_passed": 1.0}
    assert reward == 2.5


def test_clear_rate_by_map_kind(default):
    """Unset, a police clears RCRS's 10 m² per cycle on maps from files, 20 on generated cities;
    a scenario's value wins; and each clearing step of a run removes exactly that much."""
    from rescue_des.engine import clear_rate_for

    from_file = default.with_changes(**{"map.format": "legacy", "map.path": "somewhere"})
    assert clear_rate_for(default) == 20.0
    assert clear_rate_for(from_file) == 10.0
    assert clear_rate_for(from_file.with_changes(**{"police.clear_rate": 7.0})) == 7.0
    unset = Simulation(default, seed=3, cycles=1)
    assert default.police.clear_rate is None and unset.live["police.clear_rate"] == 20.0
    as_run = unset.scenario_as_run()  # what a recording states: the values the run took
    assert as_run.police.clear_rate == 20.0 and as_run.fire.air_loss == unset.world.fire_params.air_loss

    steps = []
    sim = Simulation(default.with_changes(**{"police.clear_rate": 7.0}), seed=3, cycles=60)
    sim.bus.subscribe(lambda e: steps.append((e.cleared_m2, e.remaining_m2)) if e.kind == "RoadCleared" else None)
    sim.run()
    assert steps, "no police cleared anything in 60 cycles"
    assert all(done == pytest.approx(7.0) or (done < 7.0 and left == 0.0) for done, left in steps)


def test_a_map_from_files_clears_at_rcrs_rate():
    from tests.conftest import SAMPLE_MAPS

    gml = SAMPLE_MAPS / "test-gml"
    if not gml.exists():
        pytest.skip(f"{gml} not found (no sample maps on the map search path)")
    from rescue_des.city.load import scenario_at

    sim = Simulation(scenario_at(gml), seed=1, cycles=1)  # a map folder: the default scenario on it
    assert sim.live["police.clear_rate"] == 10.0


def test_a_gml_maps_own_aftershocks_strike_at_their_cycles(tmp_path):
    """A GML scenario.xml's aftershocks strike at their cycles, scaled by min(1, intensity), and
    not when the scenario says ``use_map_aftershocks = false``; they are no script action."""
    from tests.test_gml import TINY_AREAS, TINY_NODES, make_gml, scenario_with, write_map

    scenario_xml = scenario_with(
        '<scenario:civilian scenario:location="50"/>',
        '<scenario:aftershock scenario:time="7" scenario:intensity="2.5"/>',
        '<scenario:aftershock scenario:time="12" scenario:intensity="0.4"/>',
    )
    folder = write_map(tmp_path / "m", make_gml(TINY_NODES, TINY_AREAS), scenario_xml)
    scen = parse_scenario({"name": "tiny", "map": {"format": "gml", "path": str(folder)}})

    def shocks(scenario) -> list:
        sim = Simulation(scenario, seed=1, cycles=20, responders="none")
        seen = []
        sim.bus.subscribe(lambda e: seen.append(e) if e.kind in ("Aftershock", "ScriptFired") else None)
        sim.run()
        return seen

    seen = shocks(scen)
    assert [(e.kind, e.cycle, e.intensity) for e in seen] == [("Aftershock", 7, 1.0), ("Aftershock", 12, 0.4)]
    assert shocks(scen.with_changes(**{"map.use_map_aftershocks": False})) == []
    weak = shocks(scen.with_changes(**{"disaster.intensity": 0.5}))
    assert [e.intensity for e in weak] == [0.5, 0.2]
