"""End-to-end CLI tests of `map` and `scenario`: real processes, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

from rescue_des.city.legacy_writer import write_legacy
from rescue_des.city.summary import INFO_KEYS
from tests.conftest import make_tiny_city


def cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rescue_des", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def assert_one_line_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in lines[0]


def test_map_info_kobe(kobe_dir):
    proc = cli("map", "info", str(kobe_dir), "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert tuple(info) == INFO_KEYS
    expected = dict(
        nodes=765,
        roads=820,
        paths=208,
        buildings=740,
        civilians=79,
        fire_brigades=8,
        police_forces=7,
        ambulance_teams=7,
        refuges=5,
        fire_points=3,
    )
    assert {k: info[k] for k in expected} == expected


def test_map_info_and_render_of_written_legacy_map(tmp_path):
    write_legacy(make_tiny_city(), tmp_path / "m")
    proc = cli("map", "info", str(tmp_path / "m"), "--json")
    assert proc.returncode == 0, proc.stderr
    # road 0 is fully blocked (6 m of 6 m); road 3 keeps 3.5 m free, more than the 2 m passage
    assert json.loads(proc.stdout)["blocked_roads"] == 1
    out = tmp_path / "m.png"
    proc = cli("map", "render", str(tmp_path / "m"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_map_folder_is_one_line(tmp_path):
    write_legacy(make_tiny_city(), tmp_path)
    data = (tmp_path / "road.bin").read_bytes()
    (tmp_path / "road.bin").write_bytes(data[:-4])
    assert_one_line_error(cli("map", "info", str(tmp_path)), "road.bin", "byte offset")


def test_not_a_map_folder(tmp_path):
    assert_one_line_error(cli("map", "info", str(tmp_path)), "not a map folder")


def test_scenario_check_bad_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[run]\nseeds = 3\n")
    assert_one_line_error(cli("scenario", "check", str(path)), "bad.toml", "run.seeds", "unknown key")


def test_scenario_check_missing(tmp_path):
    assert_one_line_error(cli("scenario", "check", str(tmp_path / "x.toml")), "x.toml", "not found")


def test_scenario_schema_prints_json():
    proc = cli("scenario", "schema")
    assert proc.returncode == 0
    assert "properties" in json.loads(proc.stdout)


def test_legacy_scenario_with_missing_map_folder(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[map]\nformat = "legacy"\npath = "nowhere"\n')
    assert_one_line_error(cli("scenario", "check", str(path)), "nowhere", "not found")
