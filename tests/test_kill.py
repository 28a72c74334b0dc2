"""SIGKILL at a random moment: what is left on disk is always usable.

- ``run``: both recordings read back up to where they end (a prefix of the cycles, no error);
- ``learn``: ``results.json`` and every store are the old or the new file, never torn, and
  ``--resume`` finishes the chain with the results of an uninterrupted chain;
- ``reproduce --jobs 2`` (the whole process group killed): the same, for every chain.

The moment is drawn from ``KILL_SEED`` (default 0), printed on failure; ``for s in $(seq 20); do
KILL_SEED=$s pytest tests/test_kill.py; done`` runs 20 different moments.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from rescue_des import analysis, load_scenario
from rescue_des.experiments import ChainSpec, run_chain
from rescue_des.police.coefficients import load_coefficients
from rescue_des.reproduce import REPO_SCENARIOS

SEED = int(os.environ.get("KILL_SEED", "0"))


def moment(name: str, low: float, high: float) -> float:
    return random.Random(f"{SEED}:{name}").uniform(low, high)


def cli_process(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "rescue_des", *args],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group, so that a kill reaches the pool's workers too
    )


def kill_group_after(proc: subprocess.Popen, started, delay: float, timeout: float = 120) -> None:
    """SIGKILL the process group ``delay`` s after ``started()`` first holds."""
    deadline = time.monotonic() + timeout
    while not started():
        assert proc.poll() is None, "ended before it started"
        assert time.monotonic() < deadline
        time.sleep(0.01)
    time.sleep(delay)
    assert proc.poll() is None, f"finished within {delay:.2f} s: the kill would test nothing"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


def test_killed_run_reads_back_up_to_where_it_ends(tmp_path):
    from tests.test_record import rrd_table

    delay = moment("run", 0.0, 2.5)
    proc = cli_process("run", "--cycles", "5000", "--rerun", "r.rrd", "--mcap", "r.mcap", "--json", cwd=tmp_path)
    kill_group_after(proc, lambda: (tmp_path / "r.mcap").exists() and (tmp_path / "r.rrd").exists(), delay)
    why = f"KILL_SEED={SEED}: killed {delay:.2f} s into the run"
    rec = analysis.load(tmp_path / "r.mcap")
    assert rec.partial and rec.end is None, why
    cycles = rec.score.column("cycle").to_pylist()
    assert cycles == list(range(1, len(cycles) + 1)), why  # a prefix of the run, no gap
    assert len(analysis.summarize(rec)["police"]) == 10, why
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "RRD file has no footer": expected after a kill
        table = rrd_table(tmp_path / "r.rrd")
    scores = table.get(("score/legacy", False), {}).get("Scalars:scalars", [])
    assert len(scores) <= 5000, why
    if scores:  # chunks reach the file in order: cycles only after the static map
        assert ("city/roads", True) in table and ("city/buildings", True) in table, why


def _chain_files_read(out: Path, why: str) -> int:
    """Every file of the chain parses (old or new, never torn); the number of finished runs."""
    results = out / "results.json"
    if not results.exists():
        return 0
    rows = json.loads(results.read_text())["rows"]  # a torn file would not parse
    assert [r["run"] for r in rows] == list(range(1, len(rows) + 1)), why
    for store in sorted((out / "coefficients").glob("run-*.json")):
        load_coefficients(store)  # raises on a torn or invalid store
    return len(rows)


# long enough that the kill (at most 1.5 s in) always lands before the end, on an idle machine too
LEARN = ["learn", "--method", "prl", "--runs", "6", "--cycles", "60", "--record", "none", "--out", "c"]


@pytest.fixture(scope="module")
def uninterrupted_prl(tmp_path_factory) -> list[str]:
    out = tmp_path_factory.mktemp("whole")
    return [r["digest"] for r in run_chain(ChainSpec(load_scenario(None), "prl", 6, str(out), cycles=60)).rows]


@pytest.mark.slow
def test_killed_learn_leaves_old_or_new_files_and_resume_finishes_the_chain(tmp_path, uninterrupted_prl):
    delay = moment("learn", 0.0, 1.5)
    proc = cli_process(*LEARN, cwd=tmp_path)
    kill_group_after(proc, lambda: (tmp_path / "c").exists(), delay)
    why = f"KILL_SEED={SEED}: killed {delay:.2f} s into the chain"
    done = _chain_files_read(tmp_path / "c", why)
    assert done < 6, why
    again = subprocess.run(
        [sys.executable, "-m", "rescue_des", *LEARN, "--resume"], cwd=tmp_path, capture_output=True, text=True
    )
    assert again.returncode == 0, why + again.stderr
    assert again.stdout.count("(resumed)") == done, why
    rows = json.loads((tmp_path / "c" / "results.json").read_text())["rows"]
    assert [r["digest"] for r in rows] == uninterrupted_prl, why


# the generated stand-in named outright: without it, reproduce takes the papers' map wherever the
# map search finds it (docs/getting-started.md, the map search path), the fixture not
STAND_IN = REPO_SCENARIOS / "belbic_vc.toml"
REPRODUCE = ["reproduce", "belbic", "--scenario", str(STAND_IN), "--runs", "4", "--cycles", "60", "--jobs", "2"]
REPRODUCE += ["--record", "none", "--out", "b"]


@pytest.fixture(scope="module")
def uninterrupted_belbic(tmp_path_factory) -> dict[str, list[str]]:
    out = tmp_path_factory.mktemp("whole")
    scen = load_scenario(STAND_IN)
    return {
        name: [r["digest"] for r in run_chain(ChainSpec(scen, method, 4, str(out / name), cycles=60)).rows]
        for name, method in (("chain", "belbic"), ("uniform", "uniform"))
    }


@pytest.mark.slow
def test_killed_reproduce_with_two_jobs_resumes_to_the_same_tables(tmp_path, uninterrupted_belbic):
    delay = moment("reproduce", 0.0, 1.5)
    proc = cli_process(*REPRODUCE, cwd=tmp_path)
    kill_group_after(proc, lambda: (tmp_path / "b").exists(), delay)
    why = f"KILL_SEED={SEED}: killed {delay:.2f} s into reproduce"
    for name in uninterrupted_belbic:
        assert _chain_files_read(tmp_path / "b" / name, why) <= 4
    again = subprocess.run(
        [sys.executable, "-m", "rescue_des", *REPRODUCE, "--resume"], cwd=tmp_path, capture_output=True, text=True
    )
    assert again.returncode == 0, why + again.stderr
    for name, digests in uninterrupted_belbic.items():
        rows = json.loads((tmp_path / "b" / name / "results.json").read_text())["rows"]
        assert [r["digest"] for r in rows] == digests, why
    assert json.loads((tmp_path / "b" / "results.json").read_text())["experiment"] == "belbic"
