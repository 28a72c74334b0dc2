"""Writing outputs: checked before the work starts, written to a temporary name and renamed when
complete, so an output is the old file or the new one, never half of either.

Recordings are the exception: they are streamed while a run goes on and must be readable when
it is cut short (see ``record/mcap_sink.py`` and ``record/rerun_sink.py``); their paths are
still checked here first.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from rescue_des.errors import OutputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _first_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def check_output_folder(folder: str | Path, option: str) -> Path:
    """``folder`` created if need be and writable, else ``OutputError`` naming ``option``."""
    folder = Path(folder)
    existing = _first_existing(folder)
    if not existing.is_dir():
        where = "is a file" if existing == folder else f"is under {existing}, a file"
        raise OutputError(f"{option}: {where}, expected a folder", path=folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as exc:
        reason = exc.strerror
        if exc.errno == errno.ENOENT and folder.is_dir():  # /proc: the folder is there but takes no new file
            reason = "it takes no new files"
        raise OutputError(f"{option}: cannot write in this folder ({reason})", path=folder) from None
    return folder


def check_output_file(path: str | Path, option: str, suffix: str) -> Path:
    """``path`` is a ``suffix`` file name in a writable folder, else ``OutputError`` naming ``option``."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{option}: is a folder, expected a {suffix} file name", path=path)
    if path.suffix.lower() != suffix:
        raise OutputError(f"{option}: expected a file name ending in {suffix}", path=path)
    check_output_folder(path.parent if str(path.parent) else Path("."), option)
    return path


def replace_atomic(path: str | Path, write: Callable[[IO[bytes]], Any]) -> Path:
    """Call ``write`` on a temporary file beside ``path``, fsync it, give it the usual mode
    (0666 less the umask, as ``open`` would) and rename it over ``path``."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("wb", dir=folder, prefix=f".{path.name}.", suffix=".tmp", delete=False) as f:
            tmp = f.name
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise OutputError(f"cannot write ({exc.strerror or exc})", path=path) from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    with contextlib.suppress(OSError):  # make the rename durable where the platform allows it
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    return replace_atomic(path, lambda f: f.write(text.encode("utf-8")))


def write_json_atomic(path: str | Path, data) -> Path:
    return write_text_atomic(path, json.dumps(data, indent=2, sort_keys=True, allow_nan=False) + "\n")


def save_figure(fig, path: str | Path) -> Path:
    """A matplotlib figure as PNG, atomically (``savefig`` to a name would add ``.png`` to one without)."""
    return replace_atomic(path, lambda f: fig.savefig(f, format="png"))
