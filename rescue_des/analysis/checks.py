"""What a recording's messages must look like for ``analysis.load``: one line on the first that does not.

Every message must be a JSON object; every field its channel's JSON Schema (``record.schemas``)
knows must have that type when it is there (null stands for a NaN the writer could not put in
JSON, so it is allowed), and the fields the analysis reads must be there (``REQUIRED``).

Good files pay almost nothing: ``fast_column`` lets Arrow infer each column's type (which it
does anyway) and only when that type does not fit the schema, or a required column has nulls,
does ``first_problem`` go through the messages one by one to say which one and which field.
"""

from __future__ import annotations

import json
from typing import Any

import pyarrow as pa

from rescue_des.record import schemas

#: fields without which the summary or the plots cannot work (beyond the message being an object)
REQUIRED: dict[str, tuple[str, ...]] = {
    "/decision": ("time", "cycle", "agent", "police_index", "chosen_path", "reason"),
    "/coefficients": ("time", "cycle", "agent", "police_index"),
    "/score": ("time", "cycle", "score", "score_rsl21", "civilians_alive"),
    "/events": ("kind", "time", "cycle"),
    "/messages": ("time", "cycle", "channel", "status"),
    "/log": (),
}
#: /events kinds with fields of their own the summary reads
KIND_REQUIRED: dict[str, tuple[str, ...]] = {"RoadCleared": ("agent", "road")}

_PY_TYPES: dict[str, tuple[type, ...]] = {
    "integer": (int,),
    "number": (int, float),
    "string": (str,),
    "boolean": (bool,),
    "object": (dict,),
    "array": (list,),
}
_INT64 = 2**63
_MISSING = object()


class BadMessage(Exception):
    """A message (or metadata record) of the wrong shape; ``load`` adds the file's name."""


def json_type(prop: dict) -> str | None:
    """The JSON type a schema property asks for (``const``/``enum`` of strings: string)."""
    if "const" in prop or "enum" in prop:
        values = [prop["const"]] if "const" in prop else prop["enum"]
        if all(isinstance(v, str) for v in values):
            return "string"
        return "integer" if all(type(v) is int for v in values) else None
    kind = prop.get("type")
    if isinstance(kind, list):
        kind = next((k for k in kind if k != "null"), None)
    return kind


_WORDS = {
    "integer": ("an integer", "integers"),
    "number": ("a number", "numbers"),
    "string": ("a string", "strings"),
    "boolean": ("true or false", "true or false values"),
    "object": ("a JSON object", "JSON objects"),
    "array": ("an array", "arrays"),
}


def expected(prop: dict, plural: bool = False) -> str:
    """``prop`` in words: "an integer", "an array of numbers", ..."""
    kind = json_type(prop)
    words = _WORDS.get(kind or "", ("a JSON value", "JSON values"))[plural]
    if kind == "array" and isinstance(prop.get("items"), dict) and json_type(prop["items"]):
        words += " of " + expected(prop["items"], plural=True)
    return words


def show(value: Any) -> str:
    """A value as JSON, cut to a few dozen characters."""
    try:
        text = json.dumps(value)
    except (TypeError, ValueError, RecursionError):
        text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def what_is(value: Any) -> str:
    """The JSON kind of a value: "a JSON array", "a string", "null", ..."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    return "a JSON array" if isinstance(value, list) else "a JSON object"


def bad_value(value: Any, prop: dict) -> tuple[str, Any, dict] | None:
    """None when ``value`` fits ``prop`` (null fits anything), else (where inside, the value, its property)."""
    if value is None:
        return None
    kind = json_type(prop)
    types = _PY_TYPES.get(kind or "")
    if types is None:
        return None
    if (type(value) is bool) != (kind == "boolean") or not isinstance(value, types):
        return "", value, prop
    if kind == "integer" and not -_INT64 <= value < _INT64:
        return "", value, {"type": "integer", "description": "64-bit"}
    items = prop.get("items")
    if kind == "array" and isinstance(items, dict):
        for i, item in enumerate(value):
            bad = bad_value(item, items)
            if bad is not None:
                return f"[{i}]{bad[0]}", bad[1], bad[2]
    return None


def not_an_object(topic: str, index: int, row: Any) -> BadMessage:
    return BadMessage(
        f"{topic} message {index} is {what_is(row)} ({show(row)}), expected a JSON object "
        f"(a {schemas.schema_name(topic)})"
    )


def row_problems(row: dict, props: dict[str, dict], required: tuple[str, ...]) -> list[tuple[str, str]]:
    """(field, what is wrong with it) for every field of ``row`` that ``props`` and ``required`` refuse."""
    out = []
    for name, prop in props.items():
        value = row.get(name, _MISSING)
        if value is _MISSING or value is None:
            if name in required:
                got = "missing" if value is _MISSING else "null"
                out.append((name, f"{got}, expected {expected(prop)}"))
            continue
        bad = bad_value(value, prop)
        if bad is not None:
            where, got, inner = bad
            size = " (64-bit)" if inner.get("description") == "64-bit" else ""
            out.append((name + where, f"got {show(got)}, expected {expected(inner)}{size}"))
    return out


_EVENT_PROPS: dict[str | None, tuple[dict[str, dict], tuple[str, ...]]] = {}


def event_props(row: dict) -> tuple[dict[str, dict], tuple[str, ...]]:
    """An /events row's properties and required fields: the common ones plus its kind's."""
    kind = row.get("kind")
    key = kind if isinstance(kind, str) else None
    if key not in _EVENT_PROPS:
        props = dict(schemas.EVENTS["properties"])
        own = schemas.EVENT_KINDS.get(key) if key is not None else None
        if own is not None:
            props.update((k, v) for k, v in own["properties"].items() if k != "kind")
        _EVENT_PROPS[key] = props, REQUIRED["/events"] + (KIND_REQUIRED.get(key, ()) if key is not None else ())
    return _EVENT_PROPS[key]


def props_and_required(topic: str, row: dict, props: dict[str, dict] | None) -> tuple[dict[str, dict], tuple[str, ...]]:
    """A message's properties and required fields: its topic's, but an /events row's are its kind's."""
    if topic == "/events":
        return event_props(row)
    return props or {}, REQUIRED.get(topic, ())


def first_problem(rows: list[dict], topic: str, props: dict[str, dict] | None) -> BadMessage | None:
    """The first message of ``rows`` with a problem, as one line naming it and its field(s)."""
    for i, row in enumerate(rows):
        problems = row_problems(row, *props_and_required(topic, row, props))
        if problems:
            (name, text), rest = problems[0], problems[1:]
            more = ""
            if rest:
                names = ", ".join(n for n, _ in rest)
                more = f" (and {len(rest)} more in this message: {names})"
            return BadMessage(f"{topic} message {i}, field '{name}': {text}{more}")
    return None


def _fits(got: pa.DataType, want: pa.DataType) -> bool:
    if got == want or pa.types.is_null(got):
        return True
    if pa.types.is_integer(got) and pa.types.is_floating(want):
        return True
    if pa.types.is_list(got) and pa.types.is_list(want):
        return _fits(got.value_type, want.value_type)
    return False


def fast_column(values: list, typ: pa.DataType) -> pa.Array | None:
    """``values`` as a ``typ`` column when Arrow's own reading of them fits ``typ``; None when it does
    not (then ``first_problem`` says why, or the column is kept as the loader always did)."""
    try:
        arr = pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError, OverflowError, TypeError, ValueError):
        return None
    if arr.type == typ:
        return arr
    return arr.cast(typ) if _fits(arr.type, typ) else None
