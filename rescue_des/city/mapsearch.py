"""Where a scenario's map folder is: maps stay outside the project, so a relative path is searched.

A scenario names its map folder relative to the scenario file (``[map] path``). When it is not
there, the folders of the search path are tried in order, each joined with that path:

1. every folder in the environment variable ``RESCUE_DES_MAPS`` (``os.pathsep``-separated; the
   command line's ``--map-dir`` puts its folders first, and worker processes inherit it);
2. ``maps`` of the working folder;
3. the user's map folder, where ``rescue-des maps fetch`` installs (``$XDG_DATA_HOME/rescue_des/maps``,
   by default ``~/.local/share/rescue_des/maps``);
4. ``../shared/maps`` of the working folder (where the RoboCup Rescue sample maps sit beside a
   checkout of this project).

The first folder that exists wins. One helper serves the scenario loader (which stores the
resolved absolute folder, so a scenario sent to another process needs no search) and the map
loader (which reports every place it looked when none holds the map).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

MAPS_ENV = "RESCUE_DES_MAPS"
DEFAULT_DIRS = (Path("maps"), Path("../shared/maps"))


def user_maps_dir() -> Path:
    """The user's map folder (XDG data home), read at each call: where fetched maps go."""
    data_home = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(data_home) / "rescue_des" / "maps"


def env_dirs() -> list[Path]:
    """The folders of ``$RESCUE_DES_MAPS`` (``--map-dir``'s first), in order."""
    return [Path(p) for p in os.environ.get(MAPS_ENV, "").split(os.pathsep) if p]


def search_dirs() -> list[Path]:
    """The search path, in order: ``$RESCUE_DES_MAPS`` entries, ``./maps``, the user's map folder,
    ``../shared/maps``."""
    return [*env_dirs(), DEFAULT_DIRS[0], user_maps_dir(), *DEFAULT_DIRS[1:]]


def add_search_dirs(folders: Iterable[str | Path]) -> None:
    """Put ``folders`` first on the search path of this process and the processes it starts."""
    new = [str(Path(f)) for f in folders]
    if not new:
        return
    old = [p for p in os.environ.get(MAPS_ENV, "").split(os.pathsep) if p]
    os.environ[MAPS_ENV] = os.pathsep.join(new + [p for p in old if p not in new])


def candidates(base_dir: str | Path, path: str | Path) -> list[Path]:
    """Every folder that may hold the map ``path`` of a scenario in ``base_dir``, in search order."""
    path = Path(path)
    if path.is_absolute():
        return [path]
    return [Path(base_dir) / path] + [d / path for d in search_dirs()]


def find_map_folder(base_dir: str | Path, path: str | Path) -> Path | None:
    """The first existing folder among :func:`candidates` (absolute), or None."""
    for folder in candidates(base_dir, path):
        if folder.is_dir():
            return folder.resolve()
    return None
