"""CLI of learning, reproduction, analysis and viewing: a working path each, and one-line errors.

The commands run in this process (``cli.main``, as the entry point calls it): no interpreter start per case.
"""

from __future__ import annotations

import json

import pytest

from tests.conftest import assert_one_line_error as one_line_error


def test_run_with_coefficients_saves_then_continues(cli, tmp_path):
    store = tmp_path / "alpha.json"
    first = cli("run", "--police", "prl", "--cycles", "60", "--coefficients", str(store), "--json", "--no-record")
    assert first.code == 0, first.err
    saved = json.loads(store.read_text())
    assert saved["format"] == "rescue_des.coefficients" and saved["method"] == "prl"
    second = cli("run", "--police", "prl", "--cycles", "60", "--coefficients", str(store), "--json", "--no-record")
    assert second.code == 0, second.err
    assert json.loads(second.out)["digest"] != json.loads(first.out)["digest"]  # it started from the saved α


def test_run_refuses_a_store_of_another_method(cli, tmp_path):
    store = tmp_path / "alpha.json"
    assert cli("run", "--police", "prl", "--cycles", "10", "--coefficients", str(store), "--no-record").code == 0
    one_line_error(
        cli("run", "--police", "belbic", "--coefficients", str(store), "--no-record"),
        "alpha.json",
        "method",
    )


def test_run_refuses_a_malformed_store(cli, tmp_path):
    store = tmp_path / "alpha.json"
    store.write_text("{not json")
    one_line_error(cli("run", "--police", "prl", "--coefficients", str(store), "--no-record"), "alpha.json", "line 1")


def test_learn_writes_its_files(cli, tmp_path):
    proc = cli("learn", "--method", "belbic", "--runs", "2", "--cycles", "30", "--out", str(tmp_path / "c"))
    assert proc.code == 0, proc.err
    out = tmp_path / "c"
    assert len(json.loads((out / "results.json").read_text())["rows"]) == 2
    assert (out / "coefficients" / "run-002.json").exists()
    for png in ("learning_curve.png", "alpha_trajectory.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    assert (out / "recordings" / "run-002.mcap").exists() and not (out / "recordings" / "run-001.mcap").exists()


@pytest.mark.slow
def test_reproduce_belbic_small(cli, tmp_path):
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
    )
    assert proc.code == 0, proc.err
    assert "(paper)" in proc.out and (tmp_path / "b" / "table.md").exists()
    # the learner's final α (a store: each police its own α) says how many of uniform's choices it changes
    final = next(line for line in (tmp_path / "b" / "table.md").read_text().splitlines() if "final α |" in line)
    assert "uniform's choices changed" in proc.out and final.rstrip(" |").endswith("%")
    data = json.loads((tmp_path / "b" / "results.json").read_text())
    assert len(data["rows"]) == len(data["uniform_rows"]) == 2


@pytest.mark.slow
def test_reproduce_force_makes_the_placement_anew_and_resume_keeps_it(cli, tmp_path):
    """``--force`` replaces the chains and so the runs that place their α; ``--resume`` keeps
    them (the placement always resumed, so a forced reproduce after a model change mixed the new
    chains with reference runs of the old model)."""
    args = ["reproduce", "belbic", "--runs", "2", "--cycles", "10", "--jobs", "1", "--record", "none"]
    args += ["--landscape-seeds", "2", "--out", str(tmp_path / "b")]
    assert cli(*args).code == 0
    log = tmp_path / "b" / "landscape" / "runs.jsonl"
    runs = [json.loads(line) for line in log.read_text().splitlines()]
    marked = [{**r, "score": 999.0} if r["row"] == "uniform" else r for r in runs]
    log.write_text("".join(json.dumps(r) + "\n" for r in marked))
    assert cli(*args, "--resume").code == 0
    assert "| uniform | 1.00 1.00 1.00 1.00 1.00 1.00 1.00 1.00 | 999.00 |" in (tmp_path / "b" / "table.md").read_text()
    assert cli(*args, "--force").code == 0
    table = (tmp_path / "b" / "table.md").read_text()
    assert "999.00" not in table and "| uniform | 1.00" in table


def test_reproduce_takes_a_map_folder_as_run_does(cli, tmp_path):
    """``--scenario`` takes what ``run`` takes: a map folder runs the default scenario on it (it
    passed the check before ``--out`` was made, and then failed as "not a file")."""
    from tests.test_gml import TINY_AREAS, TINY_NODES, make_gml, write_map

    folder = write_map(tmp_path / "tiny", make_gml(TINY_NODES, TINY_AREAS))
    proc = cli(
        "reproduce", "prl", "--scenario", str(folder), "--runs", "2", "--cycles", "5", "--jobs", "1",
        "--record", "none", "--landscape-seeds", "0", "--out", str(tmp_path / "p"),
    )  # fmt: skip
    assert proc.code == 0, proc.err
    assert f"On {folder}." in proc.out
    data = json.loads((tmp_path / "p" / "results.json").read_text())
    assert list(data["scenarios"]) == ["tiny"]


def test_reproduce_refuses_two_scenarios_of_one_name_before_out(cli, tmp_path):
    """Two scenarios named alike would share out/chains/NAME: one line, exit 2, no --out made."""
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "city.toml").write_text("[run]\ncycles = 3\n")
    out = tmp_path / "p"
    one_line_error(
        cli(
            "reproduce",
            "prl",
            "--scenario",
            str(tmp_path / "a" / "city.toml"),
            "--scenario",
            str(tmp_path / "b" / "city.toml"),
            "--out",
            str(out),
        ),
        "--scenario",
        "'city'",
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["learn", "--method", "sarsa"], ["--method"]),
        (["learn", "--method", "prl", "--runs", "0"], ["--runs"]),
        (["learn", "--method", "prl", "--record", "some"], ["--record"]),
        (["reproduce", "rl"], ["belbic or prl"]),
        (["reproduce", "prl", "--jobs", "0"], ["--jobs"]),
        (["analyze", "missing.mcap"], ["missing.mcap"]),
        (["view", "missing.rrd"], ["missing.rrd"]),
    ],
)
def test_bad_arguments_are_one_line_errors(cli, args, needles):
    one_line_error(cli(*args), *needles)


def test_view_refuses_a_file_that_is_not_a_recording(cli, tmp_path):
    (tmp_path / "x.rrd").write_text("hello")
    one_line_error(cli("view", str(tmp_path / "x.rrd")), "x.rrd", "not a Rerun recording")
