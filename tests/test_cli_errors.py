"""What a user sees on each mistake: one line on stderr naming the option, file or key, exit 2.

Command-line mistakes (1), output paths (3, 4), bounds (5), chain folders (6),
messages that say more (9) and the smaller ones (10). Every case runs in this process.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import rescue_des
from rescue_des.city.legacy_writer import write_legacy
from tests.conftest import assert_one_line_error, make_tiny_city

# ---- 1. command-line mistakes -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["run", "--seed", "abc"], ["rescue-des run", "--seed", "integer"]),
        (["run", "--bogus"], ["rescue-des run", "--bogus"]),
        (["analyze"], ["rescue-des analyze", "FILE.mcap"]),
        (["bogus"], ["No such command", "bogus"]),
        (["run", "--police"], ["--police", "requires an argument"]),
        (["learn", "--runs", "2"], ["rescue-des learn", "--method"]),
        (["map", "render"], ["rescue-des map render", "--out"]),
        (["learn", "--method", "prl", "--resume", "--force"], ["--resume and --force"]),
    ],
)
def test_command_line_mistakes_are_one_line(cli, args, needles):
    assert_one_line_error(cli(*args), *needles)


def test_version(cli):
    res = cli("--version")
    assert res.code == 0 and res.out.strip() == f"rescue-des {rescue_des.__version__}" and not res.err


def test_the_installed_entry_point_exits_2_on_a_mistake(tmp_path):
    """The real process (``python -m rescue_des``, as the console script): exit code and one line."""
    proc = subprocess.run(
        [sys.executable, "-m", "rescue_des", "run", "--seed", "abc"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert_one_line_error(proc, "--seed")


def test_help_names_values_not_python_types(cli):
    for command in (["run"], ["reproduce"], ["learn"], ["view"], ["map", "render"]):
        res = cli(*command, "--help")
        assert res.code == 0, res.err
        for python_type in ("<bool>", "list[Path]"):  # options show a metavar (N, FILE, DIR), flags none
            assert python_type not in res.out, (command, python_type, res.out)
        options = res.out[res.out.index("Options:") :]
        assert "<int>" not in options and "<path>" not in options
    assert "--scenario FILE" in cli("reproduce", "--help").out


# ---- 3, 4. output paths -------------------------------------------------------------------------


@pytest.fixture
def a_file(tmp_path) -> Path:
    path = tmp_path / "FILE"
    path.write_text("not a folder")
    return path


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["run", "--mcap", "{file}/x.mcap"], ["--mcap", "is a file, expected a folder"]),
        (["run", "--rerun", "/proc/x.rrd"], ["--rerun", "/proc", "cannot write", "takes no new files"]),
        (["run", "--mcap", "/sys/x.mcap"], ["--mcap", "/sys", "cannot write"]),
        (["run", "--mcap", "{dir}"], ["--mcap", "is a folder, expected a .mcap file"]),
        (["run", "--rerun", "x.mcap"], ["--rerun", "ending in .rrd"]),
        (["analyze", "x.mcap", "--plots", "{file}"], ["--plots", "is a file, expected a folder"]),
        (["map", "render", "--out", "/proc/x.png"], ["--out", "/proc", "cannot write"]),
        (["map", "render", "--out", "x.txt"], ["--out", "ending in .png"]),
        (["map", "render", "--out", "noext"], ["--out", "ending in .png"]),
        (["map", "render", "--out", "{dir}"], ["--out", "is a folder"]),
        (["learn", "--method", "prl", "--out", "{file}"], ["--out", "is a file"]),
        (["reproduce", "prl", "--out", "{file}/sub"], ["--out", "a file"]),
        (["run", "--coefficients", "{dir}"], ["--coefficients", "is a folder"]),
    ],
)
def test_unwritable_or_wrong_outputs_are_one_line(cli, tmp_path, a_file, args, needles):
    if any(a.startswith(("/proc", "/sys")) for a in args) and os.access("/sys", os.W_OK) and os.geteuid() != 0:
        pytest.skip("/sys is writable here")
    args = [a.format(file=a_file, dir=tmp_path) for a in args]
    assert_one_line_error(cli(*args), *needles)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["FILE"]  # and nothing was written


def test_map_render_writes_exactly_the_file_it_names(cli, tmp_path):
    write_legacy(make_tiny_city(), tmp_path / "m")
    res = cli("map", "render", str(tmp_path / "m"), "--out", "city.png")
    assert res.code == 0, res.err
    assert res.out.strip() == "city.png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["city.png", "m"]


# ---- 5. bounds -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["run", "--cycles", "1000000000"], ["--cycles", "100,000"]),
        (["run", "--seed", "-1"], ["--seed"]),
        (["run", "--seed", str(2**63)], ["--seed"]),
        (["learn", "--method", "prl", "--runs", "100000"], ["--runs", "10,000"]),
        (["learn", "--method", "prl", "--cycles", "100001"], ["--cycles"]),
        (["learn", "--method", "prl", "--gamma", "1e9"], ["--gamma"]),
        (["reproduce", "prl", "--jobs", "100000"], ["--jobs"]),
        (["reproduce", "prl", "--runs", "1"], ["--runs"]),
        (["reproduce", "prl", "--landscape-seeds", "1"], ["--landscape-seeds"]),
        (["reproduce", "belbic", "--landscape-seeds", "5000"], ["--landscape-seeds"]),
        (["view", "x.rrd", "--port", "70000"], ["--port"]),
    ],
)
def test_counts_are_bounded(cli, args, needles):
    assert_one_line_error(cli(*args), *needles)


@pytest.mark.parametrize(
    ("toml", "key"),
    [
        ("[run]\ncycles = 1000000000\n", "run.cycles"),
        ("[run]\ncycle_seconds = 1e12\n", "run.cycle_seconds"),
        ("[run]\nseed = 9223372036854775808\n", "run.seed"),
        ("[population]\ncivilians = 1000000000\n", "population.civilians"),
        ("[population]\npolice_forces = 100000\n", "population.police_forces"),
        ("[population.keep]\nfire_brigades = -1\n", "population.keep.fire_brigades"),
        ("[fire]\nair_loss = 1.5\n", "fire.air_loss"),
        ("[fire]\nair_lost = 0.1\n", "fire.air_lost"),
        ("[perception]\nfar_fire_m_per_cycle = -1\n", "perception.far_fire_m_per_cycle"),
        ("[police]\nclear_rate = 0\n", "police.clear_rate"),
        ('[police]\nclear_rate = "fast"\n', "police.clear_rate"),
        ('[police]\nknowledge = "everything"\n', "police.knowledge"),
        # found by a review: each of these crashed a run, hung it, or ran something else
        ("[disaster]\nrandom_ignition_rate = inf\n", "disaster.random_ignition_rate"),
        ("[disaster]\nrandom_ignition_rate = 1e30\n", "disaster.random_ignition_rate"),
        ("[run]\ncycle_seconds = 0.1\n", "run.cycle_seconds"),
        ("[police]\nclear_rate = inf\n", "police.clear_rate"),
        ("[disaster]\npassage_width = nan\n", "disaster.passage_width"),
        ('[disaster]\npassage = "lanes"\n', "disaster.passage"),  # a generated map records no lanes
        ('[[script]]\naction = "aftershock"\ncycle = 3\nintensity = 1\ncenter = [nan, 0]\n', "script[0].center"),
        (
            '[[script]]\naction = "set"\ncycle = 3\nkey = "disaster.random_ignition_rate"\nvalue = 1e30\n',
            "key script[0].value",
        ),
        ('[run]\ncycles = 10\n[[script]]\naction = "ignite"\ncycle = 20\nbuildings = [1]\n', "key script[0].cycle"),
        ('name = "../../escape"\n', "key name"),
        ('name = "a/b"\n', "key name"),
        ('[map]\npath = "../kobe-legacy"\n', "map.format"),
        ("[map.generate]\nbuildings = 50\n[population]\nrefuges = 100\n", "population.refuges"),
        ('[map]\nformat = "legacy"\npath = "x"\n[population]\ncivilians = 200\n', "key population.civilians"),
    ],
)
def test_scenario_counts_are_bounded(cli, tmp_path, toml, key):
    (tmp_path / "s.toml").write_text(toml)
    assert_one_line_error(cli("scenario", "check", "s.toml"), "s.toml", key)


def test_scenario_check_refuses_what_run_refuses(cli, tmp_path):
    """A script naming a building the map lacks: ``check`` said ok and ``run`` refused it."""
    (tmp_path / "s.toml").write_text('[[script]]\naction = "ignite"\ncycle = 2\nbuildings = [999999]\n')
    for args in (["scenario", "check", "s.toml"], ["run", "s.toml", "--cycles", "3", "--no-record"]):
        assert_one_line_error(cli(*args), "s.toml", "script[0].buildings", "999999")


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full (a device that is always full)")
@pytest.mark.parametrize("suffix", ["mcap", "rrd"])
def test_a_full_disk_while_recording_is_one_line(cli, tmp_path, suffix):
    (tmp_path / f"full.{suffix}").symlink_to("/dev/full")
    option = "--mcap" if suffix == "mcap" else "--rerun"
    assert_one_line_error(cli("run", "--cycles", "5", option, f"full.{suffix}"), f"full.{suffix}", "cannot write")


# ---- 6. chains: other settings, stale files, --force -------------------------------------------


@pytest.mark.slow
def test_learn_refuses_a_resume_with_other_settings_and_a_folder_of_another_chain(cli, tmp_path):
    base = ["learn", "--method", "prl", "--runs", "2", "--cycles", "5", "--record", "none", "--out", "c"]
    assert cli(*base).code == 0
    for other in (["--gamma", "0.2"], ["--cycles", "6"], ["--method", "belbic"]):
        line = assert_one_line_error(cli(*base, *other, "--resume"), "results.json", "use another --out")
        assert "chain of 2 runs" in line
    assert_one_line_error(cli(*base), "results.json", "--resume", "--force", "chain of 2 runs")
    assert cli(*base, "--resume").code == 0  # the same settings go on (here: nothing left to run)


@pytest.mark.slow
def test_learn_force_replaces_an_older_longer_chain(cli, tmp_path):
    long = ["learn", "--method", "prl", "--cycles", "5", "--record", "all", "--out", "c"]
    assert cli(*long, "--runs", "3").code == 0
    assert cli(*long, "--runs", "2", "--force").code == 0
    out = tmp_path / "c"
    assert sorted(p.name for p in (out / "coefficients").iterdir()) == ["run-001.json", "run-002.json"]
    assert sorted(p.stem for p in (out / "recordings").iterdir()) == ["run-001", "run-001", "run-002", "run-002"]
    assert len(json.loads((out / "results.json").read_text())["rows"]) == 2


@pytest.mark.slow
def test_reproduce_refuses_a_folder_of_other_chains_before_running_any(cli, tmp_path):
    args = ["reproduce", "belbic", "--runs", "2", "--cycles", "5", "--jobs", "1", "--record", "none", "--out", "b"]
    assert cli(*args).code == 0
    assert_one_line_error(cli(*args), "results.json", "--force")
    assert_one_line_error(cli(*args[:-2], "--cycles", "6", "--out", "b", "--resume"), "key 'cycles'")
    assert cli(*args, "--force").code == 0


# ---- 9. messages that say more -------------------------------------------------------------------


def test_a_missing_map_names_the_scenario_and_key(cli, tmp_path, a_file):
    (tmp_path / "s.toml").write_text('[map]\nformat = "legacy"\npath = "no/such/map"\n')
    assert_one_line_error(cli("run", "s.toml"), "s.toml", "map.path", "no/such/map", "not found")
    (tmp_path / "f.toml").write_text(f'[map]\nformat = "legacy"\npath = "{a_file.name}"\n')
    assert_one_line_error(cli("map", "info", "f.toml"), "f.toml", "map.path", "is a file")


def test_a_map_file_given_for_its_folder_says_so(cli, tmp_path):
    write_legacy(make_tiny_city(), tmp_path / "m")
    line = assert_one_line_error(cli("map", "info", str(tmp_path / "m" / "node.bin")), "node.bin", "give the folder")
    assert "UTF-8" not in line


def test_run_takes_a_map_folder_as_map_info_does(cli, tmp_path):
    write_legacy(make_tiny_city(), tmp_path / "m")
    res = cli("run", "m", "--cycles", "3", "--json", "--no-record")
    assert res.code == 0, res.err
    assert json.loads(res.out)["scenario"] == "m"


def test_a_store_without_a_version_says_it_is_missing(cli, tmp_path):
    (tmp_path / "a.json").write_text(json.dumps({"format": "rescue_des.coefficients", "method": "prl"}))
    line = assert_one_line_error(cli("run", "--police", "prl", "--coefficients", "a.json", "--no-record"), "a.json")
    assert "key 'version': is missing" in line and "None" not in line


# ---- 10. smaller ones ----------------------------------------------------------------------------


def test_run_table_gives_humans_alive_of_all(cli):
    res = cli("run", "--cycles", "3", "--no-record")
    assert res.code == 0, res.err
    row = next(line for line in res.out.splitlines() if "humans alive" in line)
    assert "/ 98" in row  # 70 civilians + 10 + 10 + 8 agents


def test_outputs_have_the_usual_file_mode(cli, tmp_path):
    old = os.umask(0o022)
    try:
        res = cli("learn", "--method", "prl", "--runs", "1", "--cycles", "5", "--record", "none", "--out", "c")
        assert res.code == 0, res.err
        assert cli("run", "--cycles", "3", "--no-record", "--police", "prl", "--coefficients", "a.json").code == 0
    finally:
        os.umask(old)
    for path in (
        tmp_path / "c" / "results.json",
        tmp_path / "c" / "coefficients" / "run-001.json",
        tmp_path / "a.json",
    ):
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path
    assert stat.S_IMODE((tmp_path / "c" / "learning_curve.png").stat().st_mode) == 0o644


def test_learning_plots_tick_whole_runs(tmp_path, monkeypatch):
    from rescue_des import experiment_plots
    from rescue_des.experiments import ChainResult

    chain = ChainResult(
        "prl", "x", "prl", rows=[{"run": k, "score": 50.0 + k, "alpha_mean": [1.0] * 8} for k in (1, 2, 3)]
    )
    ticks = []
    monkeypatch.setattr(experiment_plots, "save_figure", lambda fig, path: ticks.append(fig.axes[0].get_xticks()))
    experiment_plots.learning_curve([chain], tmp_path / "l.png", "t")
    experiment_plots.alpha_trajectory(chain, tmp_path / "a.png", "t")
    assert len(ticks) == 2
    for t in ticks:
        assert len(t) and all(float(x).is_integer() for x in t), t


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
@pytest.mark.slow
def test_a_pipe_given_as_an_input_file_is_refused_without_hanging(tmp_path):
    """Opening a pipe nobody writes to blocked for ever; reading a device never ended."""
    os.mkfifo(tmp_path / "s.toml")
    write_legacy(make_tiny_city(), tmp_path / "m")
    (tmp_path / "m" / "gisini.txt").unlink()
    os.mkfifo(tmp_path / "m" / "gisini.txt")
    for args, needle in (
        (["run", "s.toml", "--cycles", "3", "--no-record"], "s.toml"),
        (["map", "info", "m"], "gisini.txt"),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "rescue_des", *args], capture_output=True, text=True, timeout=60, cwd=tmp_path
        )
        assert_one_line_error(proc, needle, "not a regular file")


def test_reproduce_with_a_missing_scenario_makes_no_out_folder(cli, tmp_path):
    assert_one_line_error(cli("reproduce", "belbic", "--scenario", "nothere.toml", "--out", "rp"), "nothere.toml")
    assert not (tmp_path / "rp").exists()


def _gml_map(folder: Path, scenario: str | None = None, gml: str | None = None) -> Path:
    from tests.test_gml import TINY_AREAS, TINY_NODES, TINY_SCENARIO, make_gml, write_map

    return write_map(folder, gml or make_gml(TINY_NODES, TINY_AREAS), scenario or TINY_SCENARIO)


def _legacy_map(folder: Path, edit=None, without_blockades: bool = False) -> Path:
    import numpy as np

    write_legacy(make_tiny_city(), folder)
    if without_blockades:  # road.bin's block field is read only without blockades.lst
        (folder / "blockades.lst").unlink()
    if edit is not None:
        path, at, value = edit(folder)
        ints = np.frombuffer(path.read_bytes(), "<i4").copy()
        ints[at] = value
        path.write_bytes(ints.tobytes())
    return folder


def _node_id_on_first_road(folder: Path):
    import numpy as np

    node_id = int(np.frombuffer((folder / "node.bin").read_bytes(), "<i4")[5])
    return folder / "road.bin", 5, node_id


@pytest.mark.parametrize(
    "make, needles",
    [
        (
            lambda d: _gml_map(d, scenario=TINY_AFTERSHOCK.format('scenario:time="1" scenario:intensity="0.5"')),
            ["scenario.xml", "line 3", "time expects a cycle from 2"],
        ),
        (
            lambda d: _gml_map(d, scenario=TINY_AFTERSHOCK.format('scenario:time="9" scenario:intensity="x"')),
            ["scenario.xml", "intensity expects a number"],
        ),
        (
            lambda d: _gml_map(d, gml='<?xml version="1.0"?>\n<Topology xmlns="http://www.opengis.net/app"/>\n'),
            ["map.gml", "expected rcr:map", "Meijo"],
        ),
        (lambda d: _legacy_map(d, _node_id_on_first_road), ["road.bin", "is in both node.bin and road.bin"]),
        (lambda d: _legacy_map(d, lambda f: (f / "road.bin", 15, -3), True), ["road.bin", "block -3 mm"]),
    ],
    ids=["aftershock at cycle 1", "aftershock intensity", "Meijo format", "id in two files", "negative block"],
)
def test_the_map_inputs_read_as_rcrs_reads_them_fail_in_one_line(cli, tmp_path, make, needles):
    folder = make(tmp_path / "m")
    assert_one_line_error(cli("map", "info", str(folder)), *needles)


TINY_AFTERSHOCK = (
    '<?xml version="1.0" encoding="UTF-8"?>\n<scenario:scenario xmlns:scenario="urn:roborescue:map:scenario">\n'
    "  <scenario:aftershock {}/>\n</scenario:scenario>\n"
)


# ---- the smaller cases: a refusal, not a silent or misleading answer ------------------------------


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["run", "--seed"], ["rescue-des run:", "--seed", "requires an argument", "'rescue-des run --help'"]),
        (["--map-dir", ".", "map", "render", "--out"], ["rescue-des map render:", "'rescue-des map render --help'"]),
        (["run", "--seed", "1.0"], ["rescue-des run", "--seed", "whole number", "'1.0'"]),
        (["run", "--cycles", "2.0"], ["--cycles", "whole number"]),
        (["learn", "--method", "prl", "--runs", "2.0"], ["--runs", "whole number"]),
        (["landscape", "virtual_city", "--seeds", "3.5"], ["--seeds", "whole number"]),
        (["run", "--no-record", "--rerun", "x.rrd"], ["--no-record and --rerun"]),
        (["run", "--no-record", "--mcap", "x.mcap"], ["--no-record and --mcap"]),
        (["run", "--police", "none", "--coefficients", "x.json"], ["--coefficients", "police 'none'"]),
        (["landscape"], ["rescue-des landscape", "SCENARIO"]),  # not hundreds of runs on a default
    ],
)
def test_the_smaller_cases_are_one_line_and_write_nothing(cli, tmp_path, args, needles):
    assert_one_line_error(cli(*args), *needles)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("line", ["seed = 3.0", "cycles = 2.0", "seed = true", 'cycles = "3"'])
def test_a_count_in_a_scenario_file_is_an_integer_as_on_the_command_line(cli, tmp_path, line):
    (tmp_path / "s.toml").write_text(f"[run]\n{line}\n")
    key = "run." + line.split()[0]
    assert_one_line_error(cli("scenario", "check", "s.toml"), "s.toml", key, "whole number")


def test_a_count_given_to_the_python_api_is_an_integer_too():
    from rescue_des import run

    with pytest.raises(TypeError, match="whole number"):
        run(None, cycles=2.0)


def test_resume_removes_what_the_unfinished_runs_left(cli, tmp_path):
    """Run 3 was cut short with its recordings open; resumed with ``--record none`` it must not
    finish beside its old partial recording (results.json would list it as done)."""
    from rescue_des.police.coefficients import load_coefficients

    base = ["learn", "--method", "prl", "--cycles", "5", "--record", "none", "--out", "c"]
    assert cli(*base, "--runs", "2").code == 0
    chain = tmp_path / "c"
    (chain / "recordings").mkdir()
    kept = chain / "recordings" / "run-002.mcap"
    stale = [chain / "recordings" / f"run-003.{suffix}" for suffix in ("rrd", "mcap", "rrd.compact")]
    for path in [kept, *stale, chain / "coefficients" / "run-003.json"]:
        path.write_bytes(b"left by an interrupted run")
    res = cli(*base, "--runs", "3", "--resume")
    assert res.code == 0, res.err
    assert kept.exists() and not any(p.exists() for p in stale)
    load_coefficients(chain / "coefficients" / "run-003.json")  # the finished run's own store
    assert [r["run"] for r in json.loads((chain / "results.json").read_text())["rows"]] == [1, 2, 3]


@pytest.mark.parametrize("command", [["scenario", "schema"], ["--version"], ["analyze", "{mcap}"]])
def test_a_closed_stdout_ends_quietly(tmp_path, command):
    """``rescue-des analyze … | head``: no message, exit 141 as for a program that SIGPIPE ended."""
    mcap = tmp_path / "r.mcap"
    if "{mcap}" in command:
        from tests.conftest import run_cli

        assert run_cli("run", "--cycles", "5", "--mcap", mcap, "--json").code == 0
    args = [a.format(mcap=mcap) for a in command]
    proc = subprocess.Popen(
        [sys.executable, "-m", "rescue_des", *args], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.close()  # the reader is gone before the first write
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert proc.returncode == 141 and not err, err
