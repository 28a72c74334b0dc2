"""A disk that fills while a command writes: one line naming the file it could not write, exit 2,
and the other recording closed, or read back up to its last flush.

A real full disk is a small tmpfs (mounting one needs root: CI runs as root; elsewhere those
tests are skipped and the file-size-limit ones, RLIMIT_FSIZE, still run). ``/dev/full`` fails at
the first write, which is the easy case: ``test_cli_errors`` has it.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from rescue_des import analysis
from tests.fuzz_cases import Disk, cli_process, finish, mcap_reads, one_line, rrd_reads, rrd_verifies

RUN = ["run", "--rerun", "{d}/a.rrd", "--mcap", "{d}/a.mcap", "--json"]


@pytest.fixture
def tmpfs(tmp_path):
    if not Disk.can_mount():
        pytest.skip("mounting a tmpfs needs root (CI runs as root); the file-size-limit tests still run")

    def make(kib: int) -> Disk:
        return Disk(tmp_path / "disk", kib)

    return make


def _run_on(disk: Disk, args: list[str], cwd: Path) -> str:
    d = str(disk.folder)
    code, _, err = finish(cli_process([a.format(d=d) for a in args], cwd, disk.preexec()))
    return one_line(code, err, (2,), f"{args} on {disk.kib} KiB")


@pytest.mark.parametrize(
    "sinks",
    [RUN, ["run", "--rerun", "{d}/a.rrd", "--json"], ["run", "--mcap", "{d}/a.mcap", "--json"]],
    ids=["both", "rrd", "mcap"],
)
def test_a_run_on_a_disk_that_fills_is_one_line(tmpfs, tmp_path, sinks):
    """300 KiB holds the static city and some cycles of the default run, not all of it."""
    with tmpfs(300) as disk:
        line = _run_on(disk, sinks, tmp_path)
        assert "cannot write" in line and "No space left on device" in line and str(disk.folder) in line, line
        assert "Traceback" not in line
        for name, reads in (("a.mcap", lambda p: mcap_reads(p, closed=False)), ("a.rrd", rrd_reads)):
            other = disk.folder / name
            if other.exists() and name not in line:  # the recording that did not fail first
                reads(other)


@pytest.mark.slow
def test_learn_on_a_disk_that_fills_is_one_line(tmpfs, tmp_path):
    with tmpfs(300) as disk:
        line = _run_on(disk, ["learn", "--method", "prl", "--runs", "3", "--record", "all", "--out", "{d}/l"], tmp_path)
        assert "No space left on device" in line and f"{disk.folder}/l/" in line, line
        assert "(run " in line and "--resume" in line, line  # which run, and that the runs before are kept


def test_a_disk_full_at_the_first_write_of_either_file(tmpfs, tmp_path):
    with tmpfs(8) as disk:  # two pages: the MCAP's header and schemas do not fit
        assert "No space left on device" in _run_on(disk, [*RUN, "--cycles", "5"], tmp_path)


@pytest.mark.parametrize("kib", [100])
def test_a_file_size_limit_is_one_line(tmp_path, kib):
    """RLIMIT_FSIZE (no root needed): a write past it fails with EFBIG, the way a full disk fails."""
    disk = Disk(tmp_path / "disk", kib)
    disk.folder.mkdir()
    line = _run_on(disk, [*RUN, "--cycles", "300"], tmp_path)
    assert "cannot write" in line and "File too large" in line, line


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full (a device that is always full)")
@pytest.mark.parametrize("full", ["rrd", "mcap"])
def test_the_recording_that_did_not_fail_is_closed(tmp_path, full):
    """One file on a full device, the other on a good disk: the good one is closed whole."""
    from rescue_des import load_scenario, run
    from rescue_des.errors import RecordingError

    paths = {"rrd": tmp_path / "r.rrd", "mcap": tmp_path / "r.mcap"}
    os.symlink("/dev/full", paths[full])
    with pytest.raises(RecordingError, match=rf"r\.{full}: cannot write \(No space left on device\)"):
        run(load_scenario(None), cycles=20, rerun=paths["rrd"], mcap=paths["mcap"])
    if full == "rrd":
        assert analysis.load(paths["mcap"]).end is not None  # the MCAP's end record: closed, marked incomplete
    else:
        rrd_verifies(paths["rrd"])  # the .rrd's footer: closed
