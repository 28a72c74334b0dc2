"""CLI of learning, reproduction, analysis and viewing: a working path each, and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "rescue_des", *args], capture_output=True, text=True, timeout=600, cwd=cwd
    )


def one_line_error(proc, *needles):
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for needle in needles:
        assert needle in lines[0]


def test_run_with_coefficients_saves_then_continues(tmp_path):
    store = tmp_path / "alpha.json"
    first = cli(
        "run", "--police", "prl", "--cycles", "60", "--coefficients", str(store), "--json", "--no-record", cwd=tmp_path
    )
    assert first.returncode == 0, first.stderr
    saved = json.loads(store.read_text())
    assert saved["format"] == "rescue_des.coefficients" and saved["method"] == "prl"
    second = cli(
        "run", "--police", "prl", "--cycles", "60", "--coefficients", str(store), "--json", "--no-record", cwd=tmp_path
    )
    assert second.returncode == 0, second.stderr
    assert json.loads(second.stdout)["digest"] != json.loads(first.stdout)["digest"]  # it started from the saved α


def test_run_refuses_a_store_of_another_method(tmp_path):
    store = tmp_path / "alpha.json"
    assert (
        cli(
            "run", "--police", "prl", "--cycles", "10", "--coefficients", str(store), "--no-record", cwd=tmp_path
        ).returncode
        == 0
    )
    one_line_error(
        cli("run", "--police", "belbic", "--coefficients", str(store), "--no-record", cwd=tmp_path),
        "alpha.json",
        "method",
    )


def test_run_refuses_a_malformed_store(tmp_path):
    store = tmp_path / "alpha.json"
    store.write_text("{not json")
    one_line_error(
        cli("run", "--police", "prl", "--coefficients", str(store), "--no-record", cwd=tmp_path), "alpha.json", "line 1"
    )


def test_learn_writes_its_files(tmp_path):
    proc = cli(
        "learn", "--method", "belbic", "--runs", "2", "--cycles", "30", "--out", str(tmp_path / "c"), cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "c"
    assert len(json.loads((out / "results.json").read_text())["rows"]) == 2
    assert (out / "coefficients" / "run-002.json").exists()
    for png in ("learning_curve.png", "alpha_trajectory.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    assert (out / "recordings" / "run-002.mcap").exists() and not (out / "recordings" / "run-001.mcap").exists()


def test_reproduce_belbic_small(tmp_path):
    proc = cli(
        "reproduce",
        "belbic",
        "--runs",
        "2",
        "--cycles",
        "30",
        "--jobs",
        "1",
        "--record",
        "none",
        "--out",
        str(tmp_path / "b"),
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "(paper)" in proc.stdout and (tmp_path / "b" / "table.md").exists()
    data = json.loads((tmp_path / "b" / "results.json").read_text())
    assert len(data["rows"]) == len(data["uniform_rows"]) == 2


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["learn", "--method", "sarsa"], ["--method"]),
        (["learn", "--runs", "0"], ["--runs"]),
        (["learn", "--record", "some"], ["--record"]),
        (["reproduce", "rl"], ["belbic or prl"]),
        (["reproduce", "prl", "--jobs", "0"], ["--jobs"]),
        (["analyze", "missing.mcap"], ["missing.mcap"]),
        (["view", "missing.rrd"], ["missing.rrd"]),
    ],
)
def test_bad_arguments_are_one_line_errors(tmp_path, args, needles):
    one_line_error(cli(*args, cwd=tmp_path), *needles)


def test_view_refuses_a_file_that_is_not_a_recording(tmp_path):
    (tmp_path / "x.rrd").write_text("hello")
    one_line_error(cli("view", str(tmp_path / "x.rrd"), cwd=tmp_path), "x.rrd", "not a Rerun recording")
