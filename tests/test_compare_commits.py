"""``bench/compare_commits.py`` refuses what it cannot compare in one line, before any run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "bench" / "compare_commits.py"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["no-such-revision"], "is not a commit"),
        (["HEAD", "--cases", "default"], "is not CITY:RESPONDERS"),
        (["HEAD", "--cases", "town:all"], "is not CITY:RESPONDERS"),
        (["HEAD", "--rounds", "0"], "at least 1"),
        (["HEAD", "--rounds", "x"], "invalid int value"),
        ([], "required: base"),
    ],
)
def test_bad_arguments_get_one_line_and_exit_code_2(args, needle) -> None:
    out = subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr


def test_vc2006_without_its_map_is_refused_in_one_line(tmp_path) -> None:
    """Run from a folder with no maps beside it and no RESCUE_DES_MAPS: the papers' map is not found."""
    env = {k: v for k, v in os.environ.items() if k != "RESCUE_DES_MAPS"}
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "HEAD", "--cases", "vc2006:all"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        env=env,
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "vc2006: its map folder vc-legacy is not on the map search path" in lines[0], out.stderr
