"""The shipped scenarios are package data: run by name and listed from any folder, and the papers'
stand-ins are their own settings wherever the package is installed (the wheel itself: .ci/wheel_check.sh)."""

from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import pytest

from rescue_des.city.mapsearch import MAPS_ENV
from rescue_des.reproduce import papers_scenarios
from rescue_des.scenarios_index import shipped_dir, shipped_names
from tests.conftest import REPO, SAMPLE_MAPS, assert_one_line_error


@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """A working folder outside the checkout, with no map on the search path."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv(MAPS_ENV, "")
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    return work


def test_the_package_lists_every_package_and_ships_the_scenarios_folder():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    top = REPO / "rescue_des"
    found = {".".join(p.relative_to(REPO).parts) for p in [top, *top.rglob("*")] if p.is_dir()}
    found = {name for name in found if "__pycache__" not in name}
    assert set(config["packages"]) == found | {"rescue_des.scenarios"}  # a folder not listed is not installed
    assert config["package-dir"] == {"rescue_des.scenarios": "scenarios"}
    assert config["package-data"]["rescue_des.scenarios"] == ["*.toml"]
    assert config["package-data"]["rescue_des.data"] == ["*.json"]
    assert (top / "data" / "rcrs-maps.json").is_file()
    assert not (REPO / "rescue_des" / "scenarios").exists()  # one copy: the top-level folder


def test_in_a_checkout_the_shipped_scenarios_are_the_top_level_folder():
    assert shipped_dir() == REPO / "scenarios"
    assert shipped_names() == sorted(p.stem for p in (REPO / "scenarios").glob("*.toml"))
    assert {"vc2006", "belbic_vc", "virtual_city", "virtual_city_b"} <= set(shipped_names())


def test_run_by_name_from_any_folder(cli, elsewhere):
    got = cli("run", "belbic_vc", "--cycles", "2", "--no-record", "--json")
    assert got.code == 0, got.err
    assert json.loads(got.out)["scenario"] == "belbic_vc"


def test_an_unknown_name_lists_the_shipped_ones(cli, elsewhere):
    assert_one_line_error(cli("run", "vc2007", "--no-record"), "vc2007", "vc2006_belbic", "scenario list")


def test_a_folder_here_of_a_shipped_name_wins(cli, elsewhere, gml_dir):
    shutil.copytree(gml_dir, elsewhere / "belbic_vc")
    got = cli("map", "info", "belbic_vc", "--json")
    assert got.code == 0, got.err
    assert json.loads(got.out)["buildings"] == 37


def test_a_missing_map_says_which_it_needs_and_how_to_get_it(cli, elsewhere):
    line = assert_one_line_error(cli("run", "vc2006", "--no-record"), "vc2006.toml", "'vc-legacy'", "--map-dir")
    assert "maps fetch VC-legacy" in line and str(elsewhere.parent.parent / "xdg") in line


def test_scenario_list_says_where_each_map_is(cli, elsewhere, tmp_path):
    listed = cli("scenario", "list", "--json")
    assert listed.code == 0, listed.err
    rows = {r["name"]: r for r in json.loads(listed.out)}
    assert set(rows) == set(shipped_names())
    assert rows["vc2006"]["map_path"] == "vc-legacy" and rows["vc2006"]["found"] is None
    assert rows["belbic_vc"]["map"] == "generated"
    (tmp_path / "shelf" / "vc-legacy").mkdir(parents=True)
    found = json.loads(cli("scenario", "list", "--json", "--map-dir", tmp_path / "shelf").out)
    assert {r["name"]: r["found"] for r in found}["vc2006"] == str(tmp_path / "shelf" / "vc-legacy")
    text = cli("scenario", "list").out
    assert "rescue-des run" in text and "vc2006_belbic" in text


def test_the_stand_ins_are_the_papers_settings_without_the_map(elsewhere):
    (belbic,), where = papers_scenarios("belbic")
    assert belbic.name == "belbic_vc" and "stand-in" in where and "maps fetch VC-legacy" in where
    pop = belbic.population
    assert (pop.ambulance_teams, pop.police_forces, pop.fire_brigades) == (2, 4, 5)
    prl, _ = papers_scenarios("prl")
    assert [s.name for s in prl] == ["virtual_city", "virtual_city_b"]


def test_run_by_name_with_map_dir_after_the_command(cli, elsewhere):
    if not (SAMPLE_MAPS / "vc-legacy" / "node.bin").exists():
        pytest.skip(f"{SAMPLE_MAPS / 'vc-legacy'} not found (no sample maps on the map search path)")
    got = cli("run", "vc2006", "--map-dir", SAMPLE_MAPS, "--cycles", "2", "--no-record", "--json")
    assert got.code == 0, got.err
    assert json.loads(got.out)["scenario"] == "vc2006"
    (scen,), where = papers_scenarios("belbic")  # --map-dir stays on the search path of this process
    assert scen.name == "vc2006_belbic" and str(Path(SAMPLE_MAPS).resolve() / "vc-legacy") in where
