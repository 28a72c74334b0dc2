"""Errors a user can act on: each names the file, the key or offset, and what was expected.

The CLI turns any ``RescueDesError`` into one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import os
import signal
import stat
from pathlib import Path
from typing import NoReturn


class RescueDesError(Exception):
    """Base of every error caused by bad input rather than by a bug."""

    def __init__(self, message: str, *, path: str | Path | None = None) -> None:
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if self.path else message)


class ScenarioError(RescueDesError):
    """A scenario file is missing, malformed, or has a key or value out of range."""


class MapFormatError(RescueDesError):
    """A map file is missing, truncated, padded, malformed, or refers to ids it lacks."""


class CoefficientsError(RescueDesError):
    """A coefficient store is unreadable or does not match the scenario's police."""


class RecordingError(RescueDesError):
    """A recording cannot be read or written."""


class OutputError(RescueDesError):
    """An output path cannot be written: a folder where a file is expected, a read-only place, a wrong suffix."""


class UsageError(RescueDesError):
    """A command-line mistake: an unknown option, a missing argument, a value of the wrong type or range."""


class Interrupted(Exception):
    """A run stopped by SIGINT (Ctrl-C), or by SIGTERM where the process takes it as Ctrl-C (the
    command line does). The message says how far it went and what was kept, so a script can tell
    an aborted run from a finished one (the CLI prints it and exits 130, or 143 for SIGTERM)."""

    def __init__(self, message: str, signum: int = signal.SIGINT) -> None:
        # both in args: what rebuilds an exception from its args (pickling, simpy) keeps the signal
        super().__init__(message, int(signum))

    def __str__(self) -> str:
        return str(self.args[0])

    @property
    def signum(self) -> int:
        return int(self.args[1])

    @property
    def exit_code(self) -> int:
        """What a shell reports for a process ended by the signal: 128 + its number."""
        return 128 + self.signum

    @property
    def verb(self) -> str:
        return "terminated (SIGTERM)" if self.signum == SIGTERM else "interrupted"


#: SIGTERM's number where the platform has none (Windows has no kill -TERM to send)
SIGTERM = int(getattr(signal, "SIGTERM", 15))


class Terminated(BaseException):
    """SIGTERM (``kill``, ``timeout``, a container's stop) where the command line takes it as Ctrl-C:
    raised by ``raise_terminated`` as SIGINT raises KeyboardInterrupt, and caught beside it
    (``STOPS``). A BaseException, so no ``except Exception`` swallows it, and typer, which turns
    KeyboardInterrupt into exit code 130, lets it through to the CLI's own message."""


#: what a signal raises into the work: catch these together
STOPS = (KeyboardInterrupt, Terminated)


#: the signals the command line's handlers raised into the work. Each ends the command, so one
#: still here when a run is about to begin was swallowed on the way (by a library's bare
#: ``except:``, say), and the run does not begin (``runner``)
RAISED: list[int] = []


def raise_terminated(signum, frame) -> NoReturn:
    """A SIGTERM handler: ``Terminated``, where the work is."""
    RAISED.append(int(signum))
    raise Terminated


def raise_interrupt(signum, frame) -> NoReturn:
    """The command line's SIGINT handler: KeyboardInterrupt, as Python's own, but noted."""
    RAISED.append(int(signum))
    raise KeyboardInterrupt


def signal_of(exc: BaseException) -> int:
    """The signal that stopped the work, from what it raised (``Interrupted``, ``Terminated``,
    KeyboardInterrupt)."""
    if isinstance(exc, Interrupted):
        return exc.signum
    return SIGTERM if isinstance(exc, Terminated) else int(signal.SIGINT)


#: no input of ours (a scenario, a map file, a store) comes near this; a device or pipe has no size
MAX_INPUT_BYTES = 2**31


def read_input(path: str | Path, error: type[RescueDesError], *, max_bytes: int | None = MAX_INPUT_BYTES) -> bytes:
    """The bytes of an input file, or ``error`` with one line: not found, a folder, unreadable.

    Also refused, before it is read whole: what is not a regular file (a device such as
    /dev/zero or a pipe has no size and may never end, or hang at open) and a file larger than
    ``max_bytes`` (``None``: no bound, for a caller that knows its input).
    """
    path = Path(path)
    try:
        return path.read_bytes() if max_bytes is None else _read_bounded(path, error, max_bytes)
    except FileNotFoundError:
        raise error("file not found", path=path) from None
    except IsADirectoryError:
        raise error("is a folder, expected a file", path=path) from None
    except OSError as exc:
        raise error(f"cannot read file: {exc.strerror}", path=path) from None


def _size(n: int) -> str:
    return f"{n / 2**20:g} MiB" if n >= 2**20 else f"{n} bytes"


def _read_bounded(path: Path, error: type[RescueDesError], max_bytes: int) -> bytes:
    # O_NONBLOCK: opening a pipe with no writer must not hang before fstat can refuse it
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise IsADirectoryError
        if not stat.S_ISREG(info.st_mode):
            kind = "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) else "a pipe or socket"
            raise error(f"is {kind}, not a regular file; expected a file of at most {_size(max_bytes)}", path=path)
        size, data = info.st_size, b""
        if size <= max_bytes:
            with os.fdopen(fd, "rb", closefd=False) as f:
                data = f.read(max_bytes + 1)  # one byte more: a file that grew since fstat is refused too
            size = max(size, len(data))
    finally:
        os.close(fd)
    if size > max_bytes:
        raise error(f"is {_size(size)}, larger than the {_size(max_bytes)} this input may be", path=path)
    return data
