"""Plug-in learners: a class written outside the package (``examples/softmax_learner.py``) runs
with ``run --police SPEC``, ``learn`` and chains in worker processes; its updates are recorded and
read by ``analyze``, its state goes into the coefficient store; a bad spec is one line. And the
police package imports nothing of the agents."""

from __future__ import annotations

import ast
import json
import shutil
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

from rescue_des.police import registry
from rescue_des.police.learner import CycleContext, DecisionContext, Learner, RewardContext
from tests.conftest import assert_one_line_error

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "softmax_learner.py"
SPEC = f"{EXAMPLE}:SoftmaxLearner"


def test_the_police_package_imports_nothing_of_the_agents():
    for path in sorted((REPO / "rescue_des" / "police").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            names += [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not [n for n in names if n.startswith("rescue_des.agents")], path
    code = (
        "import sys, rescue_des.police.registry, rescue_des.police.coefficients, rescue_des.police.features; "
        "print([m for m in sys.modules if m.startswith('rescue_des.agents')])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_learner_satisfies_the_protocol():
    from rescue_des.police.features import N_FEATURES
    from rescue_des.scenario import load_scenario

    assert registry.N_ALPHA == N_FEATURES  # the registry keeps its own count, to stay light
    scenario = load_scenario(None)
    for method in (*registry.known_methods(), SPEC):
        assert isinstance(registry.make_learner(method, scenario), Learner), method


def test_the_example_learns_from_contexts_made_by_hand():
    """Contexts are plain data: a learner is tested without a police or a simulation."""
    from rescue_des.scenario import load_scenario

    learner = registry.make_learner(SPEC, load_scenario(None))
    c = np.array([[10.0, 0, 0, 0, 0, 0, 0, 0], [0, 10.0, 0, 0, 0, 0, 0, 0]])
    v = c @ learner.alpha
    learner.on_decision(DecisionContext(c[0], 0, float(v[0]), 3, 7, learner.alpha, 0, c, v, np.array([7, 8])))
    assert learner.on_cycle(CycleContext(4, target=7)) is None
    update = learner.on_reward(RewardContext(7, 3.0, {"requesters": 3.0}))
    assert update["alpha_after"][0] > 1.0 > update["alpha_after"][1]  # toward the rewarded path's feature
    assert update["signals"] == {"reward": 3.0}
    state = learner.state()
    assert state["method"] == SPEC and state["alpha"] == update["alpha_after"].tolist() and state["updates"] == 1


def test_a_plugin_runs_is_recorded_read_by_analyze_and_kept_in_the_store(cli):
    first = cli(
        "run",
        "--police",
        SPEC,
        "--cycles",
        "60",
        "--mcap",
        "a.mcap",
        "--rerun",
        "a.rrd",
        "--coefficients",
        "s.json",
        "--json",
    )
    assert first.code == 0, first.err
    assert Path("a.rrd").stat().st_size > 0
    result = json.loads(first.out)
    assert result["police"] == SPEC and result["coefficient_updates"] > 0
    assert result["event_counts"]["CoefficientUpdate"] == result["coefficient_updates"]
    analyzed = cli("analyze", "a.mcap", "--json")
    assert analyzed.code == 0, analyzed.err
    summary = json.loads(analyzed.out)
    assert sum(p["coefficient_updates"] for p in summary["police"]) == result["coefficient_updates"]
    assert summary["signals"]["reward"]["count"] == result["coefficient_updates"]
    store = json.loads(Path("s.json").read_text())
    assert store["method"] == SPEC
    entries = store["police"].values()
    assert all(e["method"] == SPEC and len(e["theta"]) == 8 for e in entries)
    np.testing.assert_allclose([e["alpha"] for e in entries], np.exp([e["theta"] for e in entries]))
    updates = sum(e["updates"] for e in entries)
    assert updates == result["coefficient_updates"]
    again = cli("run", "--police", SPEC, "--cycles", "60", "--coefficients", "s.json", "--json", "--no-record")
    assert again.code == 0, again.err
    store = json.loads(Path("s.json").read_text())  # the second run went on from the first's state
    assert sum(e["updates"] for e in store["police"].values()) == updates + json.loads(again.out)["coefficient_updates"]
    assert_one_line_error(cli("run", "--police", "prl", "--coefficients", "s.json", "--no-record"), "s.json", "'prl'")


@pytest.mark.slow
def test_a_plugin_learns_in_a_chain_and_in_worker_processes(cli, tmp_path):
    from rescue_des.experiments import ChainSpec, execute
    from rescue_des.scenario import load_scenario

    res = cli("learn", "--method", SPEC, "--runs", "2", "--cycles", "60", "--out", "c", "--record", "none")
    assert res.code == 0, res.err
    rows = json.loads(Path("c/results.json").read_text())["rows"]
    stores = [json.loads(Path(f"c/coefficients/run-00{k}.json").read_text()) for k in (1, 2)]
    assert [s["method"] for s in stores] == [SPEC, SPEC]
    counts = [sum(e["updates"] for e in s["police"].values()) for s in stores]
    assert counts == [rows[0]["coefficient_updates"], rows[0]["coefficient_updates"] + rows[1]["coefficient_updates"]]
    scenario = load_scenario(None)
    specs = [
        ChainSpec(scenario, m, 2, str(tmp_path / f"p{i}"), cycles=40, record="none")
        for i, m in enumerate([SPEC, "prl"])
    ]
    serial = execute(specs[:1])
    specs = [ChainSpec(s.scenario, s.method, s.runs, s.out_dir + "j", cycles=40, record="none") for s in specs]
    parallel = execute(specs, jobs=2)
    assert [r["digest"] for r in parallel[0].rows] == [r["digest"] for r in serial[0].rows]
    assert parallel[1].method == "prl" and len(parallel[1].rows) == 2


def test_a_module_spec_is_found_in_the_current_folder(tmp_path):
    """``rescue-des`` (the console script, which does not put the current folder on sys.path)
    imports ``examples.softmax_learner`` from the folder it runs in."""
    script = Path(sys.executable).with_name("rescue-des")
    if not script.exists():
        pytest.skip("no rescue-des console script beside this interpreter")
    folder = tmp_path / "work"
    (folder / "examples").mkdir(parents=True)
    shutil.copy(EXAMPLE, folder / "examples")
    args = [str(script), "run", "--police", "examples.softmax_learner:SoftmaxLearner", "--cycles", "40", "--json"]
    out = subprocess.run([*args, "--no-record"], cwd=folder, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["police"] == "examples.softmax_learner:SoftmaxLearner"


def test_an_installed_entry_point_is_a_method_by_its_name(cli, monkeypatch):
    monkeypatch.syspath_prepend(str(REPO))  # where the package declaring it would be installed
    ep = EntryPoint("softmax", "examples.softmax_learner:SoftmaxLearner", registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "entry_points", lambda group: [ep] if group == registry.ENTRY_POINT_GROUP else [])
    Path("s.toml").write_text('name = "s"\n[police]\ncoefficients = "softmax"\n[run]\ncycles = 40\n')
    res = cli("run", "s.toml", "--json", "--no-record")
    assert res.code == 0, res.err
    assert json.loads(res.out)["police"] == "softmax" and json.loads(res.out)["coefficient_updates"] > 0
    assert_one_line_error(
        cli("run", "--police", "softmix", "--no-record"), "--police", "installed: softmax", "'softmix'"
    )


BROKEN = """
import numpy as np

class Base:
    def __init__(self, scenario):
        self.alpha = np.ones(8)
    def on_decision(self, ctx): return None
    def on_cycle(self, ctx): return None
    def on_reward(self, ctx): return None
    def state(self): return {}
    def load(self, state): pass

class NoReward:
    def __init__(self, scenario): self.alpha = np.ones(8)
    def on_decision(self, ctx): return None
    def on_cycle(self, ctx): return None
    def state(self): return {}
    def load(self, state): pass

class NoScenario(Base):
    def __init__(self): self.alpha = np.ones(8)

class SevenAlphas(Base):
    def __init__(self, scenario): self.alpha = np.ones(7)

class BadUpdate(Base):
    def on_cycle(self, ctx): return {"signals": {"x": "high"}}

def not_a_class(): pass
"""


@pytest.mark.parametrize(
    ("spec", "needles"),
    [
        ("nosuch_module_xyz:Learner", ["--police", "cannot import module 'nosuch_module_xyz'"]),
        ("json:NoSuchThing", ["--police", "module 'json' has no attribute 'NoSuchThing'"]),
        ("{file}:Missing", ["has no attribute 'Missing'"]),
        ("{file}:not_a_class", ["not_a_class: is a function, not a class"]),
        ("{file}:NoReward", ["NoReward is not a learner: it lacks on_reward"]),
        ("{file}:NoScenario", ["NoScenario() cannot be called as NoScenario(scenario)"]),
        ("missing.py:Learner", ["missing.py: no such file"]),
        ("bad spec:X", ["is not a plug-in spec"]),
        ("sarsa", ["--police", "expected uniform, expert, belbic, prl, none", "'sarsa'"]),
        ("fixed", ["--police", "'fixed'"]),
    ],
)
def test_a_bad_spec_is_one_line(cli, tmp_path, spec, needles):
    (tmp_path / "broken.py").write_text(BROKEN)
    spec = spec.replace("{file}", str(tmp_path / "broken.py"))
    assert_one_line_error(cli("run", "--police", spec, "--cycles", "5", "--no-record"), *needles)
    if spec != "fixed":  # learn does not offer fixed either, nor anything run refuses
        assert_one_line_error(cli("learn", "--method", spec, "--runs", "1", "--out", "c"), "--method")


@pytest.mark.parametrize(
    ("cls", "needles"),
    [("SevenAlphas", ["alpha is shape (7,)", "8 finite numbers > 0"]), ("BadUpdate", ["signal 'x' is 'high'"])],
)
def test_a_plugin_that_breaks_the_protocol_while_running_is_one_line(cli, tmp_path, cls, needles):
    (tmp_path / "broken.py").write_text(BROKEN)
    res = cli("run", "--police", f"{tmp_path / 'broken.py'}:{cls}", "--cycles", "40", "--no-record")
    assert_one_line_error(res, f"plug-in {tmp_path / 'broken.py'}:{cls}", *needles)


def test_a_scenarios_plugin_is_checked_by_its_form_then_resolved_at_the_run(cli):
    Path("bad.toml").write_text('name = "b"\n[police]\ncoefficients = "nosuch_module_xyz:Learner"\n')
    line = assert_one_line_error(cli("run", "bad.toml", "--no-record"), "bad.toml", "police.coefficients")
    assert "cannot import module 'nosuch_module_xyz'" in line
    Path("typo.toml").write_text('name = "t"\n[police]\ncoefficients = "prll"\n')
    assert_one_line_error(cli("scenario", "check", "typo.toml"), "typo.toml", "police.coefficients", "'prll'")
    from rescue_des.scenario import load_scenario

    assert load_scenario(Path("bad.toml")).police.coefficients == "nosuch_module_xyz:Learner"  # read, not imported


def test_the_api_takes_a_spec_and_refuses_a_bad_one_as_a_value_error():
    from rescue_des import run
    from rescue_des.scenario import load_scenario

    result = run(load_scenario(None), police=SPEC, cycles=40)
    assert result.police == SPEC and result.coefficients["method"] == SPEC
    with pytest.raises(ValueError, match="police: nosuch_module_xyz:L: cannot import"):
        run(load_scenario(None), police="nosuch_module_xyz:L", cycles=5)


def test_the_rl_environments_take_a_plugin_for_the_other_police():
    from rescue_des.rl import RescuePoliceEnv

    env = RescuePoliceEnv(others=SPEC, cycles=60)
    env.reset(seed=3)
    done = False
    while not done:
        _obs, _reward, terminated, truncated, _info = env.step(0)
        done = terminated or truncated
    assert env.result.police == SPEC and env.result.coefficient_updates > 0
    with pytest.raises(ValueError, match="others: nosuch_module_xyz:L: cannot import"):
        RescuePoliceEnv(others="nosuch_module_xyz:L")
