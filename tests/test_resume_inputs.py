"""Bad inputs of a resumed landscape or chain, an α file, a full disk and a scheduler out of reach:
each is one line on stderr naming the file and the line or key, exit 2, never a traceback, and
what was finished stays readable by --resume.

One small landscape (the default city, 5 cycles, 2 seeds, one α row: 14 runs) and one 3-run PRL
chain are made once for the module; every case works on a copy.
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import socket
from pathlib import Path

import pytest

from rescue_des.errors import OutputError, RescueDesError, UsageError
from rescue_des.landscape import MAX_ALPHA, check_landscape_folder, read_alpha_file, read_runs
from tests.conftest import assert_one_line_error, run_cli

CYCLES = "5"
ALPHAS = [{"name": "a", "alpha": [1, 1, 1, 1, 1, 1, 1, 2]}]


def landscape_args(alphas: Path, out: Path, *more) -> list:
    return [
        "landscape",
        "virtual_city",
        "--seeds",
        "2",
        "--cycles",
        CYCLES,
        "--alphas",
        alphas,
        "--jobs",
        "1",
        "--out",
        out,
        *more,
    ]


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict:
    """A finished landscape and a finished chain, not to be changed (copy them)."""
    root = tmp_path_factory.mktemp("made")
    alphas = root / "ref.json"
    alphas.write_text(json.dumps(ALPHAS))
    res = run_cli(*landscape_args(alphas, root / "lo_ref"))
    assert res.code == 0, res.err
    res = run_cli(
        "learn", "--method", "prl", "--runs", "3", "--cycles", CYCLES, "--record", "none", "--out", root / "le"
    )
    assert res.code == 0, res.err
    return {"alphas": alphas, "landscape": root / "lo_ref", "chain": root / "le"}


def copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def table(folder: Path) -> list:
    return json.loads((folder / "landscape.json").read_text())["rows"]


def records(log: Path) -> list[dict]:
    """Every line of a run log, each a JSON object (fails on a cut or merged line)."""
    return [json.loads(line) for line in log.read_text(encoding="utf-8").splitlines()]


# ---- 1. a damaged runs.jsonl on --resume --------------------------------------------------------


def _append(text: bytes):
    def damage(lines: list[bytes]) -> list[bytes]:
        return [*lines, text]

    return damage


def _edit(index: int, change):
    def damage(lines: list[bytes]) -> list[bytes]:
        entry = json.loads(lines[index])
        change(entry)
        return [*lines[:index], json.dumps(entry).encode(), *lines[index + 1 :]]

    return damage


@pytest.mark.parametrize(
    ("damage", "needles"),
    [
        (_append(b"{}"), ["line 15", "expected a run record with 'key', 'score'", "'key' is missing", "--force"]),
        (_append(b"\xff\xfe"), ["line 15", "not UTF-8"]),
        (_edit(2, lambda e: e.update(score="oops")), ["line 3", "key 'score'", "'oops'"]),
        (_edit(5, lambda e: e.pop("civilians_alive")), ["line 6", "'civilians_alive' is missing"]),
        (_edit(1, lambda e: e.update(score=10**400)), ["line 2", "key 'score'", "an integer of 401 digits"]),
        (_edit(0, lambda e: e.update(key=[1])), ["line 1", "key 'key'", "a string"]),
        (_append(b"[3]"), ["line 15", "got [3]"]),
        (_append(b"[" * 100_000), ["line 15", "not JSON"]),
    ],
)
def test_resume_refuses_a_damaged_line_of_the_run_log(made, tmp_path, damage, needles):
    out = copy(made["landscape"], tmp_path / "lo")
    log = out / "runs.jsonl"
    log.write_bytes(b"\n".join(damage(log.read_bytes().splitlines())) + b"\n")
    with pytest.raises(OutputError):
        read_runs(log)
    line = assert_one_line_error(run_cli(*landscape_args(made["alphas"], out, "--resume")), f"{log}:", *needles)
    assert line.startswith(f"error: {log}: line ")


def test_a_cut_last_line_is_run_again_and_a_whole_one_is_kept(made, tmp_path):
    """A cut last line (an interrupted write, here with bytes that are not UTF-8 as a crash may
    leave) is a run not done, run again and replaced; a whole last record without its newline is
    kept, not merged with the next."""
    ref = made["landscape"]
    lines = (ref / "runs.jsonl").read_bytes().splitlines(keepends=True)
    out = copy(ref, tmp_path / "cut")
    log = out / "runs.jsonl"
    cut = 6
    head = lines[cut][: len(lines[cut]) // 2] + b"\xce\x00\x00"
    log.write_bytes(b"".join(lines[:cut] + lines[cut + 1 :]) + head)
    res = run_cli(*landscape_args(made["alphas"], out, "--resume"))
    assert res.code == 0, res.err
    assert "[1/1]" in res.out and "[2/" not in res.out  # only the cut run ran again
    assert len(records(log)) == len(lines) and table(out) == table(ref)

    out = copy(ref, tmp_path / "whole")
    log = out / "runs.jsonl"
    log.write_bytes(b"".join([*lines[:-2], lines[-2].rstrip(b"\n")]))  # the last run missing, no newline
    res = run_cli(*landscape_args(made["alphas"], out, "--resume"))
    assert res.code == 0, res.err
    assert "[1/1]" in res.out and "[2/" not in res.out
    assert len(records(log)) == len(lines) and table(out) == table(ref)
    res = run_cli(*landscape_args(made["alphas"], out, "--resume"))
    assert res.code == 0 and not re.search(r"^\[\d+/\d+\]", res.out, re.M)  # every run was kept: none left


def test_a_run_log_that_is_no_file_is_refused_before_reading(made, tmp_path):
    out = tmp_path / "lo"
    (out / "runs.jsonl").mkdir(parents=True)
    assert_one_line_error(run_cli(*landscape_args(made["alphas"], out, "--resume")), "runs.jsonl", "is a folder")
    if Path("/dev/zero").exists():  # a device never ends: it must not be read
        (out / "runs.jsonl").rmdir()
        (out / "runs.jsonl").symlink_to("/dev/zero")
        res = run_cli(*landscape_args(made["alphas"], out, "--resume"))
        assert_one_line_error(res, "runs.jsonl", "not a regular file")


# ---- 2. extreme α files -------------------------------------------------------------------------


def _alpha_file(last: str) -> str:
    return '[{"name": "a", "alpha": [1, 1, 1, 1, 1, 1, 1, ' + last + "]}]"


@pytest.mark.parametrize(
    ("content", "needles"),
    [
        ("[" * 100_000, ["nested too deeply"]),
        (_alpha_file("9" * 5000), ["[0].alpha[7]", "<= 1e+06", "an integer of 5000 digits"]),
        (json.dumps([{"name": "a", "alpha": [1] * 7 + [10**400]}]), ["[0].alpha[7]", "an integer of 401 digits"]),
        (_alpha_file("1e308"), ["[0].alpha[7]", "<= 1e+06", "1e+308"]),
        (_alpha_file("1e400"), ["[0].alpha[7]", "inf"]),
        (_alpha_file(repr(MAX_ALPHA * 1.01)), ["[0].alpha[7]", "<= 1e+06"]),
    ],
)
def test_extreme_alpha_files_get_one_line(tmp_path, content, needles):
    path = tmp_path / "alphas.json"
    path.write_text(content)
    with pytest.raises(RescueDesError):
        read_alpha_file(path)
    res = run_cli("landscape", "virtual_city", "--alphas", path, "--seeds", "2", "--out", tmp_path / "o")
    assert_one_line_error(res, str(path), *needles)
    assert not (tmp_path / "o" / "runs.jsonl").exists()


def test_the_alpha_bound_itself_is_taken(tmp_path):
    path = tmp_path / "alphas.json"
    path.write_text(_alpha_file(repr(MAX_ALPHA)))
    assert read_alpha_file(path)[0].alpha[7] == MAX_ALPHA


# ---- 3. a full disk while the runs are appended -------------------------------------------------


class _FillsUp:
    """The run log on a disk that fills up: ``room`` records go in whole, the next one half, then
    ENOSPC (as write(2) does when the last block runs out)."""

    def __init__(self, path: Path, room: int) -> None:
        self.file = open(path, "a+b", buffering=0)  # noqa: SIM115 - closed by close()
        self.room = room

    def write(self, data) -> int:
        if self.room == 0:
            if len(data) > 1:
                return self.file.write(data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= 1
        return self.file.write(data)

    def __getattr__(self, name):
        return getattr(self.file, name)


def test_a_full_disk_is_one_line_and_what_was_written_resumes(made, tmp_path, monkeypatch):
    out = tmp_path / "lo"
    monkeypatch.setattr("rescue_des.landscape._open_log", lambda path: _FillsUp(path, room=5))
    res = run_cli(*landscape_args(made["alphas"], out))
    line = assert_one_line_error(res, f"{out / 'runs.jsonl'}: cannot write (No space left on device)", "--resume")
    assert "the 5 runs before are kept" in line
    assert len(records(out / "runs.jsonl")) == 5  # the half-written record is undone: whole lines only
    assert not (out / "landscape.json").exists()
    monkeypatch.undo()
    res = run_cli(*landscape_args(made["alphas"], out, "--resume"))
    assert res.code == 0, res.err
    assert "[9/9]" in res.out and table(out) == table(made["landscape"])


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full")
def test_dev_full_as_the_run_log_is_one_line(made, tmp_path, monkeypatch):
    """The kernel's own ENOSPC (/dev/full), where the run log is opened."""
    out = tmp_path / "lo"
    monkeypatch.setattr("rescue_des.landscape._open_log", lambda path: open("/dev/full", "a+b", buffering=0))  # noqa: SIM115
    res = run_cli(*landscape_args(made["alphas"], out))
    assert_one_line_error(res, f"{out / 'runs.jsonl'}: cannot write (No space left on device)")


# ---- 4. a scheduler out of reach ----------------------------------------------------------------


@pytest.fixture
def unused_address(monkeypatch) -> str:
    """A local port nobody listens on, and Dask's connect timeout cut to a fraction of a second."""
    pytest.importorskip("dask.distributed")  # first: config.set restores what it found, distributed's defaults too
    import dask

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with dask.config.set({"distributed.comm.timeouts.connect": "0.3s"}):
        yield f"127.0.0.1:{port}"


def test_a_scheduler_out_of_reach_is_one_line_and_leaves_no_run_log(made, tmp_path, unused_address):
    out = tmp_path / "lo"
    res = run_cli(*landscape_args(made["alphas"], out, "--scheduler", unused_address))
    assert_one_line_error(res, f"--scheduler {unused_address}: cannot connect (", "Timed out")
    assert not (out / "runs.jsonl").exists()  # nothing that would block the next attempt
    res = run_cli(*landscape_args(made["alphas"], out, "--scheduler", "bogus"))
    assert_one_line_error(res, "--scheduler bogus: cannot connect", "port")


def test_force_with_a_scheduler_out_of_reach_keeps_the_landscape(made, tmp_path, unused_address):
    """--force replaces a landscape only once the runs can go somewhere: it used to delete first."""
    out = tmp_path / "lo"
    shutil.copytree(made["landscape"], out)
    before = (out / "runs.jsonl").read_bytes()
    res = run_cli(*landscape_args(made["alphas"], out, "--force", "--scheduler", unused_address))
    assert_one_line_error(res, f"--scheduler {unused_address}: cannot connect")
    assert (out / "runs.jsonl").read_bytes() == before and (out / "landscape.json").exists()


def test_the_chains_executor_names_the_scheduler_too(unused_address):
    """``reproduce`` runs its chains through the same executor."""
    from rescue_des.experiments import run_tasks

    with pytest.raises(UsageError, match=f"--scheduler {unused_address}: cannot connect"):
        list(run_tasks(str, [1, 2], scheduler=unused_address))


def test_an_empty_run_log_is_no_landscape(tmp_path):
    """What an earlier failure before the first run left behind does not block a fresh start."""
    (tmp_path / "runs.jsonl").write_bytes(b"")
    check_landscape_folder(tmp_path, resume=False, force=False)
    (tmp_path / "runs.jsonl").write_bytes(b"{}\n")
    with pytest.raises(OutputError, match="1 finished runs"):
        check_landscape_folder(tmp_path, resume=False, force=False)


# ---- 5. a damaged results.json on learn --resume ------------------------------------------------


def _set(key, value):
    def change(done: dict) -> None:
        if isinstance(key, tuple):
            done["rows"][key[0]][key[1]] = value
        elif isinstance(key, int):
            done["rows"][key] = value
        else:
            done[key] = value

    return change


@pytest.mark.parametrize(
    ("change", "needles"),
    [
        (_set(2, {}), ["key 'rows[2]'", "'run' is missing"]),
        (_set("settings", 5), ["key 'settings'", "got 5"]),
        (_set(1, [3]), ["key 'rows[1]'", "got [3]"]),
        (_set((1, "run"), 7), ["key 'rows[1].run'", "expected 2"]),
        (_set((0, "score"), "x"), ["key 'rows[0].score'", "'x'"]),
        (_set((0, "civilians_alive"), 10**400), ["key 'rows[0].civilians_alive'", "401 digits"]),
        (_set((2, "alpha_mean"), [1, 2]), ["key 'rows[2].alpha_mean'", "8 finite numbers"]),
    ],
)
def test_learn_resume_refuses_damaged_results_in_one_line(made, tmp_path, change, needles):
    out = copy(made["chain"], tmp_path / "le")
    path = out / "results.json"
    done = json.loads(path.read_text())
    change(done)
    path.write_text(json.dumps(done))
    res = run_cli("learn", "--method", "prl", "--runs", "4", "--cycles", CYCLES, "--out", out, "--resume")
    assert_one_line_error(res, f"{path}: ", *needles, "--force")
    assert not res.out  # refused before the table's header


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b'{"rows": [', "cannot read"),  # truncated
        (b'{"rows": [], "label": "\xff"}', "cannot read"),  # not UTF-8
        (b'{"runs": []}', "no 'rows'"),
        (b'{"rows": ' + b"[" * 100_000, "nested too deeply"),
        (b'{"rows": [], "settings": ' + b"9" * 5000 + b"}", "an integer of 5000 digits"),
    ],
)
def test_learn_resume_still_refuses_unreadable_results(made, tmp_path, content, needle):
    out = copy(made["chain"], tmp_path / "le")
    (out / "results.json").write_bytes(content)
    res = run_cli("learn", "--method", "prl", "--runs", "4", "--cycles", CYCLES, "--out", out, "--resume")
    assert_one_line_error(res, str(out / "results.json"), needle)
