"""``rescue-des maps fetch``: the RoboCup Rescue server's maps at pinned commits, each file SHA-256 checked.

The maps are not part of this project (the papers' Virtual City among them), so anyone can get
them from the server's public repository. ``rescue_des/data/rcrs-maps.json`` holds the facts: for
each map the commit, the folder and every file's size and SHA-256. A map is downloaded into a
temporary folder beside its target and renamed into place only when every file matched, so a
failed, cut or tampered download leaves nothing behind.

A map installs under its name in lower case (``VC-legacy`` → ``vc-legacy``), the folder name the
shipped scenarios' ``[map] path`` use; names are matched without regard to case. The target is
the first folder of ``$RESCUE_DES_MAPS`` (``--map-dir`` puts its folders first), else the user's
map folder (``city.mapsearch.user_maps_dir``); both are on the map search path.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import urllib.error
import urllib.request
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from rescue_des.city.mapsearch import env_dirs, search_dirs, user_maps_dir
from rescue_des.errors import RescueDesError

#: where the files are downloaded from (``{base}/{commit}/{folder}/{file}``), in place of the
#: manifest's ``base_url``: a mirror, or a test's server on 127.0.0.1
URL_ENV = "RESCUE_DES_MAPS_URL"
TIMEOUT_S = 60.0
CHUNK = 1 << 20


class FetchError(RescueDesError):
    """A map cannot be fetched: unknown name, unreachable server, or a file that does not match."""


@dataclass(frozen=True)
class MapEntry:
    name: str
    format: str
    commit: str
    folder: str  # in the server's repository
    files: tuple[tuple[str, int, str], ...]  # (file name, size in bytes, SHA-256)
    note: str = ""

    @property
    def folder_name(self) -> str:
        """The folder it installs as, which scenarios name in ``[map] path``."""
        return self.name.lower()

    @property
    def size(self) -> int:
        return sum(size for _, size, _ in self.files)


def _manifest(path: str | Path | None) -> dict:
    source = resources.files("rescue_des").joinpath("data", "rcrs-maps.json") if path is None else Path(path)
    return json.loads(source.read_text(encoding="utf-8"))


def load_manifest(path: str | Path | None = None) -> dict[str, MapEntry]:
    """The maps that can be fetched, by name (the package's manifest unless ``path`` is given)."""
    data = _manifest(path)
    maps = {}
    for name, e in data["maps"].items():
        files = tuple((str(f), int(n), str(h)) for f, n, h in e["files"])
        for f, _, _ in files:  # plain names only: a file must land inside its map folder
            if not f or Path(f).name != f or f in (".", ".."):
                raise FetchError(f"manifest: map {name}: file name {f!r} is not a plain file name")
        maps[name] = MapEntry(name, e["format"], e["commit"], e["folder"], files, e.get("note", ""))
    return maps


def base_url(given: str | None = None, manifest: str | Path | None = None) -> str:
    """The download base: ``given``, else ``$RESCUE_DES_MAPS_URL``, else the manifest's."""
    url = given or os.environ.get(URL_ENV) or _manifest(manifest)["base_url"]
    if not url.startswith(("http://", "https://", "file://")):
        raise FetchError(f"base URL {url!r}: expected http://, https:// or file:// (--base-url or ${URL_ENV})")
    return url.rstrip("/")


def resolve(name: str, maps: dict[str, MapEntry]) -> MapEntry:
    """A map by its manifest name or its folder name, in any case; else one line listing the names."""
    if name in maps:
        return maps[name]
    for entry in maps.values():
        if name.lower() in (entry.name.lower(), entry.folder_name):
            return entry
    raise FetchError(f"maps fetch: unknown map {name!r}: expected one of {', '.join(maps)} (`rescue-des maps list`)")


def target_root() -> Path:
    """Where a fetched map goes: the first ``$RESCUE_DES_MAPS`` folder, else the user's map folder."""
    first = env_dirs()
    return first[0] if first else user_maps_dir()


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        while block := f.read(CHUNK):
            digest.update(block)
    return digest.hexdigest()


def mismatch(folder: Path, entry: MapEntry) -> str | None:
    """What differs between ``folder`` and the pinned map (the first file), or None when it matches."""
    for fname, size, sha in entry.files:
        path = folder / fname
        if not path.is_file():
            return f"{fname} missing"
        if path.stat().st_size != size:
            return f"{fname} is {path.stat().st_size} bytes, expected {size}"
        if _sha256(path) != sha:
            return f"{fname} has another SHA-256 than the pinned {sha[:12]}…"
    return None


def installed_at(entry: MapEntry) -> Path | None:
    """The first folder on the map search path that holds ``entry``'s folder name."""
    for d in search_dirs():
        if (d / entry.folder_name).is_dir():
            return (d / entry.folder_name).resolve()
    return None


def _download(url: str, dest: Path, size: int, sha: str, label: str) -> None:
    digest, got = hashlib.sha256(), 0
    try:
        with urllib.request.urlopen(url, timeout=TIMEOUT_S) as response, dest.open("wb") as out:
            while block := response.read(CHUNK):
                got += len(block)
                if got > size:
                    raise FetchError(f"{label}: {url} sends more than the pinned {size} bytes")
                digest.update(block)
                out.write(block)
    except urllib.error.HTTPError as exc:
        raise FetchError(f"{label}: {url}: HTTP {exc.code} {exc.reason}") from None
    except urllib.error.URLError as exc:
        raise FetchError(f"{label}: {url}: cannot download ({exc.reason})") from None
    except (OSError, ValueError) as exc:  # a timeout, a connection cut mid-file, a bad URL
        raise FetchError(f"{label}: {url}: cannot download ({exc})") from None
    if got != size:
        raise FetchError(f"{label}: {url} sent {got} bytes, expected the pinned {size}")
    if digest.hexdigest() != sha:
        raise FetchError(f"{label}: {url}: SHA-256 {digest.hexdigest()[:12]}… does not match the pinned {sha[:12]}…")


def fetch(
    entry: MapEntry,
    root: Path | None = None,
    base: str | None = None,
    force: bool = False,
    on_file=None,
) -> tuple[Path, bool]:
    """Download and install ``entry`` into ``root`` (default :func:`target_root`); returns
    (its folder, whether anything was downloaded). A folder already there that matches is kept;
    one that does not is replaced only with ``force``. Any failure removes what was downloaded
    and names the file, the URL and what was expected, in one line ending "nothing installed"."""
    root = Path(root) if root is not None else target_root()
    base = base_url(base)
    dest = root / entry.folder_name
    if dest.exists() and not force:
        problem = mismatch(dest, entry) if dest.is_dir() else "is a file"
        if problem is None:
            return dest, False
        raise FetchError(
            f"maps fetch {entry.name}: {dest} is there and is not the pinned map ({problem}); "
            "--force replaces it, or remove it"
        )
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FetchError(f"maps fetch {entry.name}: cannot make the map folder {root}: {exc.strerror}") from None
    part = Path(tempfile.mkdtemp(prefix=f".{entry.folder_name}.part-", dir=root))
    try:
        for fname, size, sha in entry.files:
            url = f"{base}/{entry.commit}/{entry.folder}/{fname}"
            try:
                _download(url, part / fname, size, sha, f"maps fetch {entry.name}: {fname}")
            except FetchError as exc:
                raise FetchError(f"{exc}; nothing installed") from None
            if on_file is not None:
                on_file(fname, size)
        mask = os.umask(0)
        os.umask(mask)
        part.chmod(0o777 & ~mask)  # mkdtemp's folder is private; the map folder is like any other
        old = None
        if dest.exists() or dest.is_symlink():  # --force: the old one goes aside, then away
            old = Path(tempfile.mkdtemp(prefix=f".{entry.folder_name}.old-", dir=root)) / "map"
            os.replace(dest, old)
        os.replace(part, dest)
        if old is not None:
            shutil.rmtree(old.parent, ignore_errors=True)
    except BaseException:
        shutil.rmtree(part, ignore_errors=True)
        raise
    return dest, True


def local_maps(known: set[str]) -> list[tuple[str, str, Path]]:
    """Map folders on the search path that the manifest does not name: (name, format, folder)."""
    seen, rows = set(known), []
    for d in search_dirs():
        if not d.is_dir():
            continue
        for sub in sorted(d.iterdir()):
            fmt = "gml" if (sub / "map.gml").is_file() else "legacy" if (sub / "node.bin").is_file() else None
            if fmt is None or sub.name.lower() in seen:
                continue
            seen.add(sub.name.lower())
            rows.append((sub.name, fmt, sub.resolve()))
    return rows


def listing(maps: dict[str, MapEntry]) -> dict:
    """What can be fetched and what is installed, for ``rescue-des maps list``."""
    rows = []
    for entry in maps.values():
        where = installed_at(entry)
        problem = mismatch(where, entry) if where is not None else None
        rows.append(
            {
                "name": entry.name,
                "folder": entry.folder_name,
                "format": entry.format,
                "files": len(entry.files),
                "bytes": entry.size,
                "commit": entry.commit,
                "note": entry.note,
                "installed": None if where is None else str(where),
                "differs": problem,
            }
        )
    local = [
        {"name": n, "format": f, "installed": str(p)} for n, f, p in local_maps({e.folder_name for e in maps.values()})
    ]
    return {
        "target": str(target_root()),
        "search_path": [str(d) for d in search_dirs()],
        "maps": rows,
        "local": local,
    }


def size_text(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n / 2**10:.0f} KiB"
