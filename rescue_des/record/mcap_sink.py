"""The MCAP sink: JSON messages on six channels, ZSTD chunks, readable even when cut short.

Channels (schema name in brackets, see ``schemas``): ``/decision`` [rescue_des.Decision],
``/coefficients`` [rescue_des.CoefficientUpdate], ``/score`` [rescue_des.ScoreSample],
``/events`` [rescue_des.Event] (every other kind, with ``kind``; a CycleState as its summary),
``/messages`` [rescue_des.Message], ``/log`` [foxglove.Log] (one line per narrative event).

``log_time`` = ``publish_time`` = ``EPOCH_NS`` + simulated seconds × 1e9. A metadata record
``rescue_des`` carries scenario, seed, version and cycles at the start; one named
``rescue_des.end`` says at ``close`` whether the run completed.

The file is written in place, not renamed at the end: chunks are small (``chunk_size``) and
the writer flushes every ``flush_cycles`` cycles, so a run killed mid-way leaves a truncated but
readable MCAP (``mcap_read.read_mcap`` reads it and says it is partial).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from mcap.well_known import SchemaEncoding
from mcap.writer import CompressionType, Writer

from rescue_des import events as ev
from rescue_des.city.prepared import PreparedCity
from rescue_des.hazards.collapse import PASSAGE_WIDTH, lanes_for
from rescue_des.record import schemas
from rescue_des.record.describe import FOXGLOVE_LEVEL, cycle_summary, describe
from rescue_des.record.sink import EPOCH_NS, check_meta

CHUNK_SIZE = 256 * 1024


def _finite(v):
    """NaN and ±inf become None (JSON has no such numbers); everything else unchanged."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, list):
        return [_finite(x) for x in v]
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    return v


#: built once: ``json.dumps`` with options builds an encoder per call (thousands of messages a run)
_ENCODE = json.JSONEncoder(separators=(",", ":"), allow_nan=False, check_circular=False).encode


def dumps(payload: dict) -> bytes:
    try:
        text = _ENCODE(payload)
    except ValueError:
        text = _ENCODE(_finite(payload))
    return text.encode()


def log_time(seconds: float) -> int:
    return EPOCH_NS + round(seconds * 1e9)


class McapSink:
    def __init__(self, path: str | Path, *, chunk_size: int = CHUNK_SIZE, flush_cycles: int = 10) -> None:
        self.path = Path(path)
        self.chunk_size = chunk_size
        self.flush_cycles = flush_cycles
        self._writer: Writer | None = None
        self._file = None
        self._failed = False
        self._pending: list[ev.Event] = []
        self.counts: dict[str, int] = {}

    # ---- framing --------------------------------------------------------------------------
    def start(self, meta: dict, prepared: PreparedCity, human_kind: np.ndarray, police_humans: np.ndarray) -> None:
        check_meta(meta)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")  # noqa: SIM115 - lives until close()
        self._failed, self._pending = False, []
        w = self._writer = Writer(self._file, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
        try:
            self._start(w, meta, prepared, human_kind, police_humans)
        except OSError:
            self._failed = True  # close() closes the file
            raise

    def _start(self, w: Writer, meta: dict, prepared: PreparedCity, human_kind, police_humans) -> None:
        w.start(profile="", library=f"rescue_des {meta['version']}")
        self._channel: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        for topic in schemas.CHANNELS:
            sid = w.register_schema(schemas.schema_name(topic), SchemaEncoding.JSONSchema, schemas.schema_bytes(topic))
            self._channel[topic] = w.register_channel(topic, "json", sid)
            self._seq[topic] = 0
        city = prepared.city
        w.add_metadata(
            "rescue_des",
            {
                "scenario": str(meta["name"]),
                "seed": str(meta["seed"]),
                "version": str(meta["version"]),
                "cycles": str(meta["cycles"]),
                "cycle_seconds": str(meta["cycle_seconds"]),
                "epoch_ns": str(EPOCH_NS),
                "city": city.name,
                "buildings": str(city.n_buildings),
                "roads": str(city.n_roads),
                "humans": str(len(human_kind)),
                "police": str(len(police_humans)),
                "scenario_json": json.dumps(meta["scenario"], sort_keys=True, default=str),
            },
        )
        self._file.flush()
        scenario = meta.get("scenario") or {}
        self._passage = float((scenario.get("disaster") or {}).get("passage_width", PASSAGE_WIDTH))
        self._road_width = np.asarray(city.road_width, float)
        self._lanes = lanes_for(str((scenario.get("disaster") or {}).get("passage", "width")), city.road_lanes)
        self._last_flush_cycle = 0
        self.counts = {}

    def close(self, complete: bool) -> None:
        if self._writer is None:
            return
        try:
            if self._failed:  # a write failed (a full disk): writing on would tear what is there
                return
            self._write_pending()
            self._writer.add_metadata(
                "rescue_des.end",
                {"complete": "true" if complete else "false", "messages": json.dumps(self.counts, sort_keys=True)},
            )
            self._writer.finish()
        finally:
            self._writer = None
            self._file.close()  # also after a failed write (a full disk): what reached the file stays readable

    # ---- events ---------------------------------------------------------------------------
    def _write(self, topic: str, t: float, payload: dict) -> None:
        stamp = log_time(t)
        self._writer.add_message(self._channel[topic], stamp, dumps(payload), stamp, sequence=self._seq[topic])
        self._seq[topic] += 1
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def __call__(self, event: ev.Event) -> None:
        if self._writer is None:
            raise RuntimeError("McapSink got an event before start() (or after close())")
        self._pending.append(event)
        if isinstance(event, ev.CycleState) and event.cycle - self._last_flush_cycle >= self.flush_cycles:
            try:
                self._write_pending()
                self._writer.flush()  # ends the chunk: a kill now loses at most flush_cycles cycles
            except OSError:
                self._failed = True
                raise
            self._last_flush_cycle = event.cycle

    def _write_pending(self) -> None:
        """The events since the last flush, in order: encoded in one tight loop (events are frozen
        snapshots), which costs about half of encoding each as the engine emits it, between its own work."""
        for event in self._pending:
            self._encode(event)
        self._pending.clear()

    def _encode(self, event: ev.Event) -> None:
        if isinstance(event, ev.CycleState):
            self._write("/events", event.time, cycle_summary(event, self._road_width, self._passage, self._lanes))
            return
        if isinstance(event, ev.ScriptFired) and event.detail.get("key") == "disaster.passage_width":
            self._passage = float(event.detail["value"])  # the run's rule from now on: the summaries follow it
        self._write(schemas.TOPIC_OF_KIND.get(event.kind, "/events"), event.time, event.to_dict())
        line = describe(event)
        if line is not None:
            stamp = log_time(event.time)
            self._write(
                "/log",
                event.time,
                {
                    "timestamp": {"sec": stamp // 1_000_000_000, "nsec": stamp % 1_000_000_000},
                    "level": FOXGLOVE_LEVEL[line.level],
                    "message": line.text,
                    "name": f"rescue_des/{line.source}",
                    "file": "",
                    "line": 0,
                },
            )
