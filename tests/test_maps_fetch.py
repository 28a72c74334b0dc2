"""`rescue-des maps fetch` and `maps list`: pinned files, SHA-256 checked, installed whole or not at all.

Every download comes from an HTTP server on 127.0.0.1 started here (no test touches the internet),
serving a tiny map made in the test, or the server's GML test map copied from the sample maps.
"""

from __future__ import annotations

import hashlib
import http.server
import json
import shutil
import threading
import tomllib
from functools import partial
from pathlib import Path

import pytest

from rescue_des.city import fetch
from rescue_des.city.mapsearch import MAPS_ENV, search_dirs, user_maps_dir
from rescue_des.scenarios_index import shipped_dir
from tests.conftest import assert_one_line_error

COMMIT = "0" * 40


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


@pytest.fixture
def mirror(tmp_path):
    """A folder served on 127.0.0.1 as ``{commit}/{folder}/{file}``; yields (folder, base URL)."""
    root = tmp_path / "mirror"
    root.mkdir()
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), partial(_Quiet, directory=str(root)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield root, f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.fixture
def home(tmp_path, monkeypatch):
    """No map on the search path but what a test puts there: the user's map folder is under tmp_path."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv(MAPS_ENV, "")
    monkeypatch.delenv(fetch.URL_ENV, raising=False)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    return user_maps_dir()


def _tiny(tmp_path, mirror_root, monkeypatch) -> fetch.MapEntry:
    """A two-file map "tiny-gml" on the mirror and in a manifest the CLI reads in place of the package's."""
    files = {"map.gml": b"<gml>tiny</gml>\n" * 50, "scenario.xml": b"<scenario/>\n"}
    folder = mirror_root / COMMIT / "maps" / "tiny" / "map"
    folder.mkdir(parents=True)
    rows = []
    for name, data in files.items():
        (folder / name).write_bytes(data)
        rows.append([name, len(data), hashlib.sha256(data).hexdigest()])
    manifest = tmp_path / "manifest.json"
    entry = {"format": "gml", "commit": COMMIT, "folder": "maps/tiny/map", "files": rows}
    manifest.write_text(json.dumps({"base_url": "https://example.invalid", "maps": {"Tiny-gml": entry}}))
    maps = fetch.load_manifest(manifest)
    monkeypatch.setattr(fetch, "load_manifest", lambda path=None: maps)
    return maps["Tiny-gml"]


def _left(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir()) if root.exists() else []


def test_the_package_manifest_pins_every_file():
    maps = fetch.load_manifest()
    assert {"VC-legacy", "Kobe-legacy", "test-gml"} <= set(maps)
    for entry in maps.values():
        assert len(entry.commit) == 40 and int(entry.commit, 16) >= 0
        assert entry.files and entry.folder.startswith("maps/")
        for name, size, sha in entry.files:
            assert "/" not in name and size > 0 and len(sha) == 64 and int(sha, 16) >= 0


def test_every_shipped_scenarios_map_folder_is_where_its_fetched_map_lands():
    maps = fetch.load_manifest()
    wanted = {tomllib.loads(p.read_text()).get("map", {}).get("path") for p in shipped_dir().glob("*.toml")}
    wanted.discard(None)
    assert "vc-legacy" in wanted
    for folder in wanted:
        assert fetch.resolve(folder, maps).folder_name == folder
    assert fetch.resolve("kobe-legacy", maps).name == "Kobe-legacy"
    assert fetch.resolve("VC-LEGACY", maps).folder_name == "vc-legacy"


def test_the_users_map_folder_is_on_the_search_path(home):
    dirs = search_dirs()
    assert dirs.index(Path("maps")) < dirs.index(home) < dirs.index(Path("../shared/maps"))


def test_fetch_installs_the_test_map_which_the_map_search_then_finds(cli, home, mirror, gml_dir, tmp_path, monkeypatch):
    root, url = mirror
    entry = fetch.load_manifest()["test-gml"]
    shutil.copytree(gml_dir, root / entry.commit / entry.folder)  # the real files: the real SHA-256 pins
    monkeypatch.setenv(fetch.URL_ENV, url)
    scenario = tmp_path / "elsewhere" / "s.toml"
    scenario.parent.mkdir()
    scenario.write_text('[map]\nformat = "gml"\npath = "test-gml"\n')
    missing = assert_one_line_error(cli("map", "info", scenario), "test-gml", "rescue-des maps fetch test-gml")
    assert str(home / "test-gml") in missing

    got = cli("maps", "fetch", "test-gml")
    assert got.code == 0, got.err
    assert "SHA-256 checked" in got.out and str(home / "test-gml") in got.out
    assert _left(home) == ["test-gml"]  # no temporary folder left beside it
    info = cli("map", "info", scenario, "--json")
    assert info.code == 0, info.err
    assert json.loads(info.out)["buildings"] == 37
    listed = json.loads(cli("maps", "list", "--json").out)
    row = next(r for r in listed["maps"] if r["name"] == "test-gml")
    assert row["installed"] == str((home / "test-gml").resolve()) and row["differs"] is None
    assert "already installed" in cli("maps", "fetch", "TEST-GML").out


def test_a_tampered_file_is_one_line_and_nothing_is_installed(cli, home, mirror, tmp_path, monkeypatch):
    root, url = mirror
    entry = _tiny(tmp_path, root, monkeypatch)
    (root / COMMIT / entry.folder / "scenario.xml").write_bytes(b"<scenaria/>\n")  # same size, other bytes
    line = assert_one_line_error(cli("maps", "fetch", "tiny-gml", "--base-url", url), "scenario.xml", "SHA-256")
    assert line.endswith("nothing installed")
    assert _left(home) == []


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        (lambda f: f.unlink(), "HTTP 404"),
        (lambda f: f.write_bytes(f.read_bytes() + b"more"), "more than the pinned"),
        (lambda f: f.write_bytes(f.read_bytes()[:-3]), "expected the pinned"),
    ],
    ids=["missing", "longer", "shorter"],
)
def test_a_failed_download_is_one_line_and_nothing_is_installed(
    cli, home, mirror, tmp_path, monkeypatch, damage, needle
):
    root, url = mirror
    entry = _tiny(tmp_path, root, monkeypatch)
    damage(root / COMMIT / entry.folder / "scenario.xml")
    monkeypatch.setenv(fetch.URL_ENV, url)
    line = assert_one_line_error(cli("maps", "fetch", "Tiny-gml"), "Tiny-gml", "scenario.xml", needle)
    assert line.endswith("nothing installed") and _left(home) == []


def test_an_unreachable_server_is_one_line(cli, home, tmp_path, monkeypatch):
    _tiny(tmp_path, tmp_path, monkeypatch)
    server = http.server.HTTPServer(("127.0.0.1", 0), _Quiet)
    port = server.server_address[1]
    server.server_close()  # nothing listens there now
    line = assert_one_line_error(cli("maps", "fetch", "tiny-gml", "--base-url", f"http://127.0.0.1:{port}"), "cannot")
    assert "nothing installed" in line and _left(home) == []


def test_an_interrupted_download_leaves_nothing(home, mirror, tmp_path, monkeypatch):
    root, url = mirror
    entry = _tiny(tmp_path, root, monkeypatch)

    def stop(name, size):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        fetch.fetch(entry, home, url, on_file=stop)
    assert _left(home) == []


def test_an_unknown_name_or_base_url_is_one_line(cli, home):
    assert_one_line_error(cli("maps", "fetch", "atlantis"), "unknown map 'atlantis'", "VC-legacy", "maps list")
    assert_one_line_error(cli("maps", "fetch", "test-gml", "--base-url", "ftp://x"), "ftp://x", "http://")


def test_map_dir_is_where_it_goes_and_another_folder_there_needs_force(cli, home, mirror, tmp_path, monkeypatch):
    root, url = mirror
    _tiny(tmp_path, root, monkeypatch)
    shelf = tmp_path / "shelf"
    (shelf / "tiny-gml").mkdir(parents=True)
    (shelf / "tiny-gml" / "map.gml").write_text("mine")
    assert_one_line_error(
        cli("maps", "fetch", "tiny-gml", "--base-url", url, "--map-dir", shelf), "is there", "--force"
    )
    assert (shelf / "tiny-gml" / "map.gml").read_text() == "mine"
    got = cli("--map-dir", shelf, "maps", "fetch", "tiny-gml", "--base-url", url, "--force")
    assert got.code == 0, got.err
    assert _left(shelf) == ["tiny-gml"] and _left(home) == []
    assert (shelf / "tiny-gml" / "map.gml").read_bytes().startswith(b"<gml>")


def test_maps_list_shows_what_can_be_fetched_and_what_is_installed(cli, home, gml_dir):
    shutil.copytree(gml_dir, home / "my-city")
    listed = cli("maps", "list")
    assert listed.code == 0, listed.err
    assert "VC-legacy" in listed.out and "not installed" in listed.out and str(home) in listed.out
    assert "my-city" in listed.out  # a map folder the manifest does not name
