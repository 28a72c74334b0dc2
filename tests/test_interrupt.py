"""Ctrl-C (SIGINT) is honest: one line saying how far the work went and what was kept, exit 130,
recordings closed so that both read back; a chain says to go on with --resume, and does.
SIGTERM (``kill``, ``timeout``, a container's stop) is taken as Ctrl-C: the same, exit 143. So is
either signal while the command is still starting (importing): one line, never a traceback."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import rescue_des
from rescue_des import analysis
from tests.conftest import assert_one_line_error, default_sigint

SIGNALS = pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
SAID = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated (SIGTERM)"}


def start(*args: str, cwd: Path, **popen) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "rescue_des", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_sigint,
        **popen,
    )


def wait_for(condition, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, f"ended before it could be interrupted: {proc.communicate()}"
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def interrupt(proc: subprocess.Popen, sig: int = signal.SIGINT) -> subprocess.CompletedProcess:
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def rrd_verifies(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )


@SIGNALS
def test_a_signal_during_a_run_closes_both_recordings_and_exits_128_plus_its_number(tmp_path, sig):
    proc = start("run", "--cycles", "100000", "--rerun", "r.rrd", "--mcap", "r.mcap", "--json", cwd=tmp_path)
    mcap = tmp_path / "r.mcap"
    wait_for(lambda: mcap.exists() and mcap.stat().st_size > 20_000, proc)  # the run is under way
    done = interrupt(proc, sig)
    line = assert_one_line_error(done, f"{SAID[sig]} at cycle", "of 100000", "recordings are partial", code=128 + sig)
    assert "r.rrd" in line and "r.mcap" in line and not done.stdout
    cycle = int(re.search(r"at cycle (\d+)", line).group(1))
    verified = rrd_verifies(tmp_path / "r.rrd")
    assert verified.returncode == 0, verified.stdout + verified.stderr
    rec = analysis.load(mcap)
    assert rec.partial and rec.end is not None  # closed (a footer and an end record), marked incomplete
    assert rec.last_cycle == cycle
    assert rec.score.column("cycle").to_pylist() == list(range(1, cycle + 1))


@pytest.mark.slow
def test_sigint_during_learn_names_resume_and_resume_finishes(tmp_path):
    args = ["learn", "--method", "prl", "--runs", "3", "--cycles", "150", "--record", "none", "--out", "c"]
    proc = start(*args, cwd=tmp_path)
    wait_for(lambda: proc.stdout.readline().startswith("   1 "), proc)  # run 1 is done
    time.sleep(0.5)  # run 2 is under way
    done = interrupt(proc)
    line = assert_one_line_error(done, "interrupted", "(run 2 of 3)", "run 1 is saved", "--resume", code=130)
    assert "at cycle" in line or "before the run started" in line  # on a busy machine run 2 may still be setting up
    rows = json.loads((tmp_path / "c" / "results.json").read_text())["rows"]
    assert [r["run"] for r in rows] == [1]
    again = subprocess.run(
        [sys.executable, "-m", "rescue_des", *args, "--resume"], capture_output=True, text=True, cwd=tmp_path
    )
    assert again.returncode == 0, again.stderr
    assert [r["run"] for r in json.loads((tmp_path / "c" / "results.json").read_text())["rows"]] == [1, 2, 3]


@pytest.mark.slow
@SIGNALS
def test_a_signal_during_reproduce_with_two_jobs_stops_the_workers(tmp_path, sig):
    args = ["reproduce", "prl", "--runs", "3", "--jobs", "2", "--record", "all", "--out", "p"]
    proc = start(*args, cwd=tmp_path)
    wait_for(lambda: any(tmp_path.glob("p/chains/*/*/recordings/run-*.mcap")), proc)
    time.sleep(0.5)
    started = time.monotonic()
    done = interrupt(proc, sig)
    assert time.monotonic() - started < 20  # the workers stopped at a cycle's end, and queued chains never began
    assert_one_line_error(done, SAID[sig], "--resume", code=128 + sig)
    for mcap in tmp_path.glob("p/chains/*/*/recordings/run-*.mcap"):
        assert analysis.load(mcap).end is not None  # every recording was closed, finished or not


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("timeout") is None, reason="needs coreutils' timeout")
def test_timeout_ends_a_run_as_ctrl_c_does(tmp_path):
    """``timeout`` passes the SIGTERM it is sent (as when its own time is up) to the command, and
    to the command's whole process group."""
    args = ["timeout", "--preserve-status", "600", sys.executable, "-m", "rescue_des"]
    args += ["run", "--cycles", "100000", "--rerun", "r.rrd", "--mcap", "r.mcap", "--json"]
    proc = subprocess.Popen(
        args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint
    )
    mcap = tmp_path / "r.mcap"
    wait_for(lambda: mcap.exists() and mcap.stat().st_size > 20_000, proc)  # the run is under way
    done = interrupt(proc, signal.SIGTERM)  # to timeout, which passes it on
    assert_one_line_error(done, "terminated (SIGTERM) at cycle", "r.rrd", "r.mcap", code=143)
    verified = rrd_verifies(tmp_path / "r.rrd")
    assert verified.returncode == 0, verified.stdout + verified.stderr
    assert analysis.load(tmp_path / "r.mcap").end is not None


#: rescue_des's own files: a traceback through one of them is ours to prevent
PACKAGE = str(Path(rescue_des.__file__).resolve().parent) + os.sep
STARTING = (0.0, 0.1, 0.25, 0.45, 0.7, 1.0, 1.5, 2.5, 4.0)  # seconds after the start: importing, parsing, running


def _entry(entry: str) -> list[str]:
    if entry == "-m":
        return [sys.executable, "-m", "rescue_des"]
    script = Path(sys.executable).with_name("rescue-des")
    if not script.exists():
        pytest.skip(f"{script}: the console script is not installed beside this interpreter")
    return [str(script)]


@pytest.mark.slow
@SIGNALS
@pytest.mark.parametrize("entry", ["-m", "console script"])
def test_a_signal_while_starting_is_one_line(tmp_path, sig, entry):
    """At any moment of start-up: one line and exit 128 + the signal's number, or, before the
    signal is taken (the interpreter not yet up), its default action, silent. The interpreter's
    own first milliseconds (site, .pth files), before any file of rescue_des runs, may still
    answer Ctrl-C with its own traceback: that one is not counted."""
    said = 0
    for delay in STARTING:
        proc = subprocess.Popen(
            [*_entry(entry), "run", "--cycles", "100000", "--no-record", "--json"],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=default_sigint,
        )
        time.sleep(delay)
        done = interrupt(proc, sig)
        why = f"{entry}, {signal.Signals(sig).name} {delay} s after the start: exit {done.returncode}: {done.stderr}"
        if "Traceback" in done.stderr:
            assert PACKAGE not in done.stderr, why  # a traceback through our code
            continue
        lines = done.stderr.strip().splitlines()
        assert len(lines) <= 1 and done.returncode in (128 + sig, -sig), why
        if lines:  # -2 after our line: Python ending by SIGINT, as a shell sees it (130)
            assert SAID[sig] in lines[0], why
            said += 1
    assert said >= 2, "too few signals reached the command's own code to test it"


@pytest.mark.slow
@SIGNALS
def test_a_signal_to_the_whole_process_group_closes_every_recording(tmp_path, sig):
    """Ctrl-C at a terminal, or ``timeout``, reaches every process of the group: each worker hears
    it from there and again from the pool's parent, and both are the one request to stop at the
    end of the cycle."""
    args = ["reproduce", "prl", "--runs", "3", "--jobs", "2", "--record", "all", "--out", "p"]
    proc = start(*args, cwd=tmp_path, start_new_session=True)
    wait_for(lambda: any(tmp_path.glob("p/chains/*/*/recordings/run-*.mcap")), proc)
    time.sleep(0.5)
    os.killpg(proc.pid, sig)
    out, err = proc.communicate(timeout=60)
    assert_one_line_error(subprocess.CompletedProcess(args, proc.returncode, out, err), SAID[sig], code=128 + sig)
    for mcap in tmp_path.glob("p/chains/*/*/recordings/run-*.mcap"):
        assert analysis.load(mcap).end is not None, mcap
    for rrd in tmp_path.glob("p/chains/*/*/recordings/run-*.rrd"):
        verified = rrd_verifies(rrd)
        assert verified.returncode == 0, verified.stdout + verified.stderr
