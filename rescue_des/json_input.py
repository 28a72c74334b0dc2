"""JSON a user hands us (coefficient stores, α files, a landscape's run log, a chain's results).

``json.loads`` crashes on some valid-looking files: nesting deeper than Python's recursion limit,
and integers of more digits than Python reads (``sys.get_int_max_str_digits``); and an integer
such as 10**400 parses but overflows every float check. Here those become one-line errors,
and values are shown short enough for one.
"""

from __future__ import annotations

import json
import math
import reprlib
import sys
from pathlib import Path
from typing import Any

from rescue_des.errors import RescueDesError

#: a JSON input of ours (a store, an α file) is a few KB: a file this big is not one
MAX_JSON_BYTES = 64 * 2**20


class LongInt(float):
    """A JSON integer too long for Python to read: kept as ±inf, so that a check for a finite
    number refuses it and names its key, and shown as what it was."""

    digits: int

    def __new__(cls, text: str) -> LongInt:
        value = super().__new__(cls, "-inf" if text.startswith("-") else "inf")
        value.digits = len(text.lstrip("-"))
        return value

    def __repr__(self) -> str:
        return f"an integer of {self.digits} digits"


def parse_int(text: str) -> int | float:
    """``json.loads(..., parse_int=parse_int)``: an integer too long to read becomes a ``LongInt``."""
    limit = sys.get_int_max_str_digits()
    return LongInt(text) if limit and len(text.lstrip("-")) > limit else int(text)


def loads(text: str) -> Any:
    """``json.loads`` that raises ``ValueError`` for every bad text, deep nesting included
    (``json.JSONDecodeError`` is one: its line and column are kept)."""
    try:
        return json.loads(text, parse_int=parse_int)
    except RecursionError:
        raise ValueError("nested too deeply") from None


def read_json(raw: bytes, error: type[RescueDesError], path: str | Path, expected: str) -> Any:
    """The JSON document in ``raw`` (a file's bytes), or ``error`` with one line: the byte
    offset of text that is not UTF-8, the line and column of bad JSON, or "nested too deeply"
    followed by what the file should hold (``expected``)."""
    try:
        return loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise error(f"byte offset {exc.start}: not UTF-8 text", path=path) from None
    except json.JSONDecodeError as exc:
        raise error(f"not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}", path=path) from None
    except ValueError as exc:
        raise error(f"not valid JSON: {exc} ({expected})", path=path) from None


def is_finite(x: Any) -> bool:
    """A finite real number (not a bool); an integer too large for a float is not."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


#: a run's score or count read back from a file is at most this: far beyond any run's, far below overflow
MAX_FIGURE = 1e12


def is_figure(value, whole: bool = False) -> bool:
    """A number (not a bool) from -MAX_FIGURE to MAX_FIGURE; with ``whole``, an integer from 0."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    if isinstance(value, float) and (whole or not is_finite(value)):
        return False
    return (0 if whole else -MAX_FIGURE) <= value <= MAX_FIGURE  # exact for ints of any size


def figure_problem(value: Any, whole: bool = False) -> str | None:
    """What is wrong with a value read back from a file as a run's figure (``is_figure``), as
    "expected ..., got ...", else None: a landscape's run log and a chain's results say it alike."""
    if is_figure(value, whole):
        return None
    what = "a whole number from 0" if whole else f"a number from {-MAX_FIGURE:g}"
    return f"expected {what} to {MAX_FIGURE:g}, got {shown(value)}"


def shown(value: Any) -> str:
    """A value read from a file, as it was written and short enough for a one-line error."""
    if isinstance(value, LongInt):
        return repr(value)
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**15:
        try:
            return f"an integer of {len(str(abs(value)))} digits"
        except ValueError:  # longer than Python will print
            return "an integer too long to print"
    if value is None or isinstance(value, bool):  # as JSON spells them
        return json.dumps(value)
    try:
        text = reprlib.repr(value)
    except (ValueError, RecursionError):
        text = f"a {type(value).__name__}"
    return text if len(text) <= 40 else f"{text[:37]}..."
