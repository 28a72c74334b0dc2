"""An MCAP recording read back into one pyarrow table per channel (``analysis.load``)."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from rescue_des.analysis import checks
from rescue_des.errors import RecordingError, RescueDesError
from rescue_des.police.features import FEATURE_NAMES
from rescue_des.record import schemas
from rescue_des.record.sink import EPOCH_NS

MCAP_MAGIC = b"\x89MCAP0\r\n"
TABLES = {
    "decisions": "/decision",
    "coefficients": "/coefficients",
    "score": "/score",
    "events": "/events",
    "messages": "/messages",
    "log": "/log",
}
LOG_LEVELS = ("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL")
MESSAGE_STATUSES = ("delivered", "failed", "over_budget", "channel_down", "no_receiver")
SCORE_COLUMNS = ("cycle", "score", "score_rsl21", "civilians_alive")
INT_METADATA = ("seed", "cycles", "epoch_ns", "buildings", "roads", "humans", "police")


# ---- tables ---------------------------------------------------------------------------------


def _arrow_type(prop: dict) -> pa.DataType | None:
    """The Arrow type of a JSON Schema property; None for an object (kept as JSON text)."""
    if "const" in prop:
        return pa.string() if isinstance(prop["const"], str) else None
    if "enum" in prop:
        return pa.string() if all(isinstance(v, str) for v in prop["enum"]) else None
    kind = prop.get("type")
    if isinstance(kind, list):
        kind = next((k for k in kind if k != "null"), None)
    if kind == "array":
        item = _arrow_type(prop.get("items", {}))
        return None if item is None else pa.list_(item)
    return {"integer": pa.int64(), "number": pa.float64(), "string": pa.string(), "boolean": pa.bool_()}.get(kind)


def _schema_columns(schema: dict) -> dict[str, pa.DataType | None]:
    return {k: _arrow_type(p) for k, p in schema.get("properties", {}).items()}


def _event_columns() -> dict[str, pa.DataType | None]:
    """Union of every /events kind's columns; a name with two types becomes JSON text (None)."""
    out = _schema_columns(schemas.EVENTS)
    for kind_schema in schemas.EVENT_KINDS.values():
        for name, typ in _schema_columns(kind_schema).items():
            if name not in out:
                out[name] = typ
            elif out[name] != typ and name != "kind":
                out[name] = None
    out["kind"] = pa.string()
    return out


def _json_text(v: Any) -> str | None:
    if v is None or isinstance(v, str):
        return v
    return json.dumps(v, sort_keys=True)


def _column(values: list, typ: pa.DataType | str | None) -> pa.Array:
    """An Arrow column; ``"infer"`` lets Arrow guess; anything that does not fit becomes JSON text."""
    if typ is not None:
        try:
            return pa.array(values) if typ == "infer" else pa.array(values, type=typ)
        except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, ValueError, OverflowError):
            pass
    return pa.array([_json_text(v) for v in values], type=pa.string())


def _table(
    rows: list[dict],
    columns: dict[str, pa.DataType | None],
    topic: str,
    drop: tuple[str, ...] = (),
    props: dict[str, dict] | None = None,
    extras: bool = True,
) -> pa.Table:
    """The rows of one channel as a table; ``checks.BadMessage`` on the first message whose shape is
    wrong (not an object, a field of the wrong type, a required field missing)."""
    if props is None:
        props = schemas.CHANNELS[topic].get("properties", {})
    names = [n for n in columns if n not in drop]
    extra: dict[str, None] = {}
    for i, row in enumerate(rows):
        if type(row) is not dict:
            raise checks.not_an_object(topic, i, row)
        if extras:
            for k in row:
                if k not in columns and k not in drop:
                    extra[k] = None
    required = checks.REQUIRED.get(topic, ())
    scanned = False
    data = {}
    for n in names:
        values = [r.get(n) for r in rows]
        typ = columns[n]
        if typ is not None:
            arr = checks.fast_column(values, typ)
            ok = arr is not None and not (n in required and arr.null_count)
        else:  # an object, or a field of several types in /events: checked in Python (few of them)
            arr = None
            ok = all(
                v is None or checks.bad_value(v, _prop(topic, props, n, r)) is None
                for v, r in zip(values, rows, strict=True)
            )
        if not ok and not scanned:
            problem = checks.first_problem(rows, topic, props)
            if problem is not None:
                raise problem
            scanned = True  # only an unknown /events kind's field does not fit: kept as before
        data[n] = arr if ok and arr is not None else _column(values, typ)
    if topic == "/events" and not scanned:
        kind = data["kind"]
        missing = any(
            pc.any(pc.and_(pc.equal(kind, k), pc.is_null(data[f]))).as_py()
            for k, fields in checks.KIND_REQUIRED.items()
            for f in fields
        )
        if missing:
            problem = checks.first_problem(rows, topic, props)
            if problem is not None:
                raise problem
    data.update({n: _column([r.get(n) for r in rows], "infer") for n in extra})
    return pa.table(data)


def _prop(topic: str, props: dict[str, dict], name: str, row: dict) -> dict:
    return checks.props_and_required(topic, row, props)[0].get(name, {})


def _with(table: pa.Table, name: str, values: list, typ: pa.DataType | str) -> pa.Table:
    return table.append_column(name, _column(values, typ))


def _flat_alpha(table: pa.Table, rows: list[dict], key: str, prefix: str) -> pa.Table:
    vectors = [list(r.get(key) or ()) for r in rows]
    for i, feature in enumerate(FEATURE_NAMES):
        table = _with(table, f"{prefix}{feature}", [v[i] if len(v) > i else None for v in vectors], pa.float64())
    return table


def _decisions_table(rows: list[dict]) -> pa.Table:
    table = _table(rows, _schema_columns(schemas.DECISION), "/decision", drop=("kind",))
    table = _flat_alpha(table, rows, "alpha", "alpha_")
    chosen = []
    for r in rows:
        cands = list(r.get("candidates") or ())
        feats = r.get("features") or ()
        p = r.get("chosen_path")
        chosen.append(feats[cands.index(p)] if p in cands and cands.index(p) < len(feats) else None)
    table = _flat_alpha(table, [{"c": c} for c in chosen], "c", "chosen_")
    return _with(table, "n_candidates", [len(r.get("candidates") or ()) for r in rows], pa.int64())


def _coefficients_table(rows: list[dict]) -> pa.Table:
    table = _table(rows, _schema_columns(schemas.COEFFICIENTS), "/coefficients", drop=("kind",))
    table = _flat_alpha(table, rows, "alpha_before", "alpha_before_")
    table = _flat_alpha(table, rows, "alpha_after", "alpha_after_")
    keys = list(dict.fromkeys(k for r in rows for k in (r.get("signals") or {})))
    for k in keys:
        table = _with(table, f"signal_{k}", [(r.get("signals") or {}).get(k) for r in rows], "infer")
    return table


LOG_COLUMNS = {
    "timestamp": None,
    "level": pa.int64(),
    "message": pa.string(),
    "name": pa.string(),
    "file": pa.string(),
    "line": pa.int64(),
}
LOG_PROPS = {
    "timestamp": {"type": "object"},
    "level": {"type": "integer"},
    **{k: v for k, v in schemas.FOXGLOVE_LOG["properties"].items() if k not in ("timestamp", "level")},
}


def _log_table(rows: list[dict], epoch_ns: int) -> pa.Table:
    base = _table(rows, LOG_COLUMNS, "/log", drop=("timestamp",), props=LOG_PROPS, extras=False)
    stamps = []
    for i, r in enumerate(rows):
        ts = r.get("timestamp")
        if ts is None:
            stamps.append(None)
        elif (
            type(ts) is dict
            and type(ts.get("sec")) is int
            and type(ts.get("nsec")) is int
            and ts["sec"] >= 0
            and ts["nsec"] >= 0
        ):
            stamps.append(ts["sec"] * 1_000_000_000 + ts["nsec"])
        else:
            raise checks.BadMessage(
                f"/log message {i}, field 'timestamp': got {checks.show(ts)}, "
                "expected an object with integers sec and nsec ≥ 0"
            )
    levels = base.column("level").to_pylist()
    return pa.table(
        {
            "log_time_ns": _column(stamps, pa.int64()),
            "time": _column([None if s is None else (s - epoch_ns) / 1e9 for s in stamps], pa.float64()),
            "level": base.column("level"),
            "level_name": _column(
                [LOG_LEVELS[v] if isinstance(v, int) and 0 <= v < len(LOG_LEVELS) else None for v in levels],
                pa.string(),
            ),
            **{k: base.column(k) for k in ("message", "name", "file", "line")},
        }
    )


# ---- the recording --------------------------------------------------------------------------


@dataclass
class Recording:
    """One MCAP recording as tables (see the module docstring for their columns)."""

    path: Path
    decisions: pa.Table
    coefficients: pa.Table
    score: pa.Table
    events: pa.Table
    messages: pa.Table
    log: pa.Table
    metadata: dict[str, Any]  # the ``rescue_des`` record: scenario, seed, version, cycles, ...
    partial: bool
    end: dict[str, str] | None = None  # the ``rescue_des.end`` record, None when missing
    error: str = ""  # why reading stopped early ("" when it did not)
    _road_path: Any = field(default=None, repr=False)

    @property
    def tables(self) -> dict[str, pa.Table]:
        return {name: getattr(self, name) for name in TABLES}

    @property
    def complete(self) -> bool:
        """The end record says the run ran to its last cycle."""
        return bool(self.end) and self.end.get("complete") == "true"

    @property
    def last_cycle(self) -> int:
        """The highest cycle any recorded message belongs to (0 when there is none)."""
        best = 0
        for name, table in self.tables.items():
            if name != "log" and table.num_rows:
                best = max(best, int(np.nanmax(table.column("cycle").to_numpy(zero_copy_only=False))))
        return best

    @property
    def partial_reason(self) -> str:
        if not self.partial:
            return ""
        if self.error:
            kind, _, detail = self.error.partition(": ")
            return f"the file is damaged ({detail.strip() or kind})"
        if self.end is None:
            return "the file is cut short: it has no end record (a run killed before it closed it)"
        if self.end.get("complete") == "true":  # the end record is there, the file's tail is not
            return "the file is cut short after its end record: every record of the run is there, its footer is not"
        return "the run stopped before its last cycle"

    def events_of(self, kind: str) -> pa.Table:
        """The ``/events`` rows of one kind (``RoadCleared``, ``AgentAction``, ...), only that kind's columns."""
        table = self.events.filter(pc.equal(self.events.column("kind"), kind))
        known = schemas.EVENT_KINDS.get(kind)
        if known is not None:
            names = [n for n in known["properties"] if n in table.column_names and n != "kind"]
        else:
            names = [n for n in table.column_names if n != "kind" and table.column(n).null_count < table.num_rows]
        return table.select(names)

    def road_path(self) -> np.ndarray | None:
        """``road_path[r]``: the path of road r, rebuilt from the recorded scenario; None if impossible."""
        if self._road_path is None:
            self._road_path = _road_path_from_metadata(self.metadata, self.path.parent)
        return None if isinstance(self._road_path, bool) else self._road_path

    def to_pandas(self, name: str):
        """One table as a pandas DataFrame (needs pandas, which rescue_des does not install)."""
        return self.tables[name].to_pandas()

    def __repr__(self) -> str:
        rows = ", ".join(f"{n}={t.num_rows}" for n, t in self.tables.items())
        return (
            f"Recording({str(self.path)!r}, scenario={self.metadata.get('scenario')!r}, "
            f"seed={self.metadata.get('seed')!r}, partial={self.partial}, {rows})"
        )


def _road_path_from_metadata(metadata: dict, folder: Path) -> np.ndarray | bool:
    """Rebuild the city's paths from ``scenario_config`` (False when the map cannot be found)."""
    config = metadata.get("scenario_config")
    if not isinstance(config, dict):
        return False
    from rescue_des.city.load import load_city
    from rescue_des.city.paths import build_paths
    from rescue_des.scenario import parse_scenario

    for base in (folder, Path.cwd()):
        try:
            city = load_city(parse_scenario(config, base_dir=str(base)))
        except (RescueDesError, OSError, ValueError, KeyError):
            continue
        if "roads" in metadata and city.n_roads != metadata["roads"]:
            continue
        return build_paths(city.n_nodes, city.road_head, city.road_tail).road_path
    return False


MAX_POLICE = 1_000_000  # the summary lists every police the metadata counts


def _metadata(raw: dict[str, str]) -> dict[str, Any]:
    """The ``rescue_des`` record with its numbers parsed; ``checks.BadMessage`` on a value that is not one."""
    out: dict[str, Any] = {}

    def bad(key: str, value: str, want: str) -> checks.BadMessage:
        return checks.BadMessage(
            f"metadata record 'rescue_des', key '{key}': got {checks.show(value)}, expected {want}"
        )

    for k, v in raw.items():
        if k in INT_METADATA:
            if not (v.isascii() and v.isdigit() and int(v) < 2**63):
                raise bad(k, v, "a whole number from 0 to 2^63-1 (as text)")
            out[k] = int(v)
        elif k == "cycle_seconds":
            try:
                seconds = float(v)
            except ValueError:
                seconds = math.nan
            if not (math.isfinite(seconds) and seconds > 0):
                raise bad(k, v, "a number of seconds > 0 (as text)")
            out[k] = seconds
        elif k == "scenario_json":
            try:
                config = json.loads(v)
            except (ValueError, RecursionError):
                config = v
            if config is not None and not isinstance(config, dict):
                raise bad(k, v, "the scenario as a JSON object")
            out["scenario_config"] = config
        else:
            out[k] = v
    police, limit = out.get("police"), min(out.get("humans", MAX_POLICE), MAX_POLICE)
    if police is not None and police > limit:
        where = f"at most the {limit} humans of the recording" if limit < MAX_POLICE else f"at most {MAX_POLICE}"
        raise bad("police", raw["police"], f"a number of police {where}")
    return out


def _check_file(path: Path) -> None:
    expected = "expected an MCAP recording (.mcap) written by rescue_des"
    if not path.exists():
        raise RecordingError(f"recording not found ({expected})", path=path)
    if path.is_dir():
        raise RecordingError(f"is a folder ({expected})", path=path)
    if not path.is_file():  # a pipe blocks at open, a device never ends
        raise RecordingError(f"is not a regular file (a device or a pipe; {expected})", path=path)
    with open(path, "rb") as f:
        head = f.read(len(MCAP_MAGIC))
    if not head:
        raise RecordingError(f"empty file ({expected})", path=path)
    if head != MCAP_MAGIC[: len(head)] or len(head) < len(MCAP_MAGIC):
        raise RecordingError(f"not an MCAP file: it does not start with the MCAP magic bytes ({expected})", path=path)


def _type_name(x: Any) -> str:
    return "None" if x is None else type(x).__name__


def as_recording(rec: Recording | str | os.PathLike, caller: str) -> Recording:
    """``rec`` itself, or the recording at that path (``load``); ``TypeError`` for anything else."""
    if isinstance(rec, Recording):
        return rec
    if isinstance(rec, str | os.PathLike):
        return load(rec)
    raise TypeError(
        f"{caller}: expected a Recording (from analysis.load) or the path of a .mcap recording, got {_type_name(rec)}"
    )


def load(path: str | Path) -> Recording:
    """Read a recording; a truncated one (killed run) gives the prefix it holds and ``partial=True``.

    ``RecordingError`` (one line naming the file) for a file that is missing, not an MCAP, not a
    rescue_des recording, or holds a message of the wrong shape: not a JSON object, a field of
    the wrong type, a field the analysis needs missing (it names the channel, the message's index
    in it from 0, the field and what was expected); or metadata that is not what the run writes.
    """
    from rescue_des.record.mcap_read import read_mcap_content

    if not isinstance(path, str | os.PathLike):
        raise TypeError(f"load: expected the path of a .mcap recording, got {_type_name(path)}")
    path = Path(path)
    _check_file(path)
    try:
        content = read_mcap_content(path)
    except OSError as exc:
        raise RecordingError(f"cannot read: {exc.strerror or exc}", path=path) from None
    except RecursionError:
        raise RecordingError(
            "a message is JSON nested too deeply to read; expected a .mcap written by rescue-des run", path=path
        ) from None
    except (KeyError, IndexError, TypeError, AttributeError) as exc:  # a damaged record read_mcap does not catch
        raise RecordingError(
            f"damaged MCAP ({type(exc).__name__}: {exc}); expected a .mcap written by rescue-des run", path=path
        ) from None
    if "rescue_des" not in content.metadata and not any(content.messages.get(t) for t in TABLES.values()):
        if content.error:  # a record that could not be read, before any of ours
            what = f"damaged before its first rescue_des record ({content.error})"
        else:
            what = "its header is cut off" if content.partial else "no rescue_des metadata record or channels"
        raise RecordingError(
            f"not a rescue_des recording: {what} (expected a .mcap written by rescue-des run)", path=path
        )
    msgs = content.messages
    try:
        metadata = _metadata(content.metadata.get("rescue_des", {}))
        epoch = metadata.get("epoch_ns", EPOCH_NS)
        tables = {
            "decisions": _decisions_table(msgs.get("/decision", [])),
            "coefficients": _coefficients_table(msgs.get("/coefficients", [])),
            "score": _table(msgs.get("/score", []), _schema_columns(schemas.SCORE), "/score", drop=("kind",)),
            "events": _table(msgs.get("/events", []), _event_columns(), "/events"),
            "messages": _table(
                msgs.get("/messages", []), _schema_columns(schemas.MESSAGE), "/messages", drop=("kind",)
            ),
            "log": _log_table(msgs.get("/log", []), epoch),
        }
    except checks.BadMessage as exc:
        raise RecordingError(str(exc), path=path) from None
    end = content.metadata.get("rescue_des.end")
    rec = Recording(
        path=path,
        **tables,
        metadata=metadata,
        partial=bool(content.partial or end is None or end.get("complete") != "true"),
        end=dict(end) if end is not None else None,
        error=content.error,
    )
    return rec
