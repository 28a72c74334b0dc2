"""The Rerun sink: a ``.rrd`` to replay a run in the viewer (map, score, police α, logs).

Entities (archetype; S static, T temporal on ``sim_time`` (duration) and ``cycle`` (sequence)):

- ``city/roads``            LineStrips2D S: one strip per road, radius = width / 2
- ``city/partitions``       LineStrips2D S: roads coloured by their path's police partition
- ``city/buildings``        LineStrips2D S strips + radii (each footprint filled by one thick closed
                            strip at half scale); T colours by fieryness, one row per CycleState
- ``city/building_outlines`` LineStrips2D S: the footprints' outlines
- ``city/refuges``          LineStrips2D S: refuge outlines, labelled
- ``city/blockades``        LineStrips2D S strips (every road); T radii = block width / 2 and colours
                            (transparent where a road has no debris), when they change
- ``agents/{kind}``         Points2D S labels ("PF 3"), radii; T positions + colours per CycleState
                            (kind = civilian | fire_brigade | police_force | ambulance_team)
- ``police/{i}/target``     LineStrips2D T: the roads of the path chosen at the last Decision
- ``police/{i}/alpha``      Scalars T (eight per row, in FEATURE_NAMES order), SeriesLines S (one
                            named line per feature): α used at each Decision, after each update
- ``score/{legacy, rsl21, humans_alive, civilians_alive, hp_ratio, building_ratio, burning,
  burnt, blocked_roads}``   Scalars T per ScoreSample, SeriesLines S
- ``decisions/{i}``         TextLog T: Decision and CoefficientUpdate of police i
- ``log``                   TextLog T: earthquake, aftershock, ignition, script, deaths

The map is logged in metres with y up: ``city``, ``agents`` and ``police`` carry a static
Transform3D that flips y for the 2D view (Rerun's 2D y axis points down).

Every temporal entity is buffered as columns and sent with ``send_columns``: one call per
entity, not one ``log`` per row (a ``log`` costs 0.1-1 ms, and a run has thousands of rows). A
run that ends within ``flush_seconds`` of wall time sends each entity once, at ``close``: one
chunk each (or chunks of ``CHUNK_BYTES``, for a big city's colours), the fewest ``rerun rrd
stats`` asks for. A longer run hands the rows so far to the
file every ``flush_seconds`` (at the end of a cycle), so a killed run loses at most that much
work: the ``.rrd`` then has no footer but its chunks read back (``RrdReader(path).stream()``).
Those flushes leave a chunk per entity per flush, so at ``close`` such a run is written again,
whole, next to the streamed file, and replaces it. So the rows stay in memory until ``close``:
per cycle that changes them a byte per building and four per road, and 17 per human each cycle
(colours are made when sent).

Rerun's file writer writes into a pipe, and a thread of ours copies it to the file (``_Drain``):
a write that fails (a full disk) fails in Python, where the sink raises it at the next cycle,
and the SDK never sees it (its own writer, failing, stops, and a later flush can wait for it
for ever).

Reproducible: the recording id comes from scenario and seed, the wall-clock timelines are off,
the start time is the fixed epoch, and the closed file holds each temporal entity as one chunk
of the whole run, however often the wall clock flushed (the batcher, which only sees the static
rows, flushes on size), so the same run gives the same chunk data (row and chunk ids, being
TUIDs, differ).
"""

from __future__ import annotations

import collections
import contextlib
import datetime
import os
import struct
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

from rescue_des import events as ev
from rescue_des.city.prepared import PreparedCity
from rescue_des.police.features import FEATURE_NAMES
from rescue_des.record.blueprint import make_blueprint
from rescue_des.record.describe import describe
from rescue_des.record.sink import EPOCH_NS, KIND_LABELS, check_meta, recording_id
from rescue_des.world import KIND_NAMES

APPLICATION_ID = "rescue_des"
HP_FULL = 10_000.0  # engine.HP_START


def _rgba(hex_colours: list[str], alpha: int = 255) -> np.ndarray:
    out = np.array([[int(h[i : i + 2], 16) for i in (1, 3, 5)] for h in hex_colours], dtype=np.uint8)
    return np.column_stack([out, np.full(len(out), alpha, np.uint8)])


#: fieryness 0 unburnt, 1-3 burning, 4 water damage, 5-7 extinguished (more damage darker), 8 burnt out
FIERYNESS_COLOURS = _rgba(
    ["#c9b99a", "#ffd83a", "#ff8a1c", "#e3261b", "#6f9fd8", "#8a8a8a", "#6a6a6a", "#4a4a4a", "#141414"]
)
KIND_COLOURS = _rgba(["#2e9e3e", "#d01ad0", "#1f4fe0", "#00b3b3"])  # civilian (healthy), FB, PF, AT
KIND_RADII = (-3.0, -6.0, -6.0, -6.0)  # UI points: visible at any zoom
DEAD = np.array([70, 70, 70, 200], np.uint8)
HURT = np.array([220, 40, 20, 255], np.uint8)
PALETTE = _rgba(
    ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"]
)
FEATURE_COLOURS = _rgba(["#1f77b4", "#2ca02c", "#d62728", "#17becf", "#e377c2", "#1f3fbf", "#8c564b", "#ff7f0e"])
ROAD_COLOUR = [120, 120, 125, 255]
BLOCKADE_COLOUR = [110, 60, 20, 235]
SCORE_FIELDS = (
    ("legacy", "score"),
    ("rsl21", "score_rsl21"),
    ("humans_alive", "humans_alive"),
    ("civilians_alive", "civilians_alive"),
    ("hp_ratio", "hp_ratio"),
    ("building_ratio", "building_ratio"),
    ("burning", "burning_buildings"),
    ("burnt", "burnt_buildings"),
    ("blocked_roads", "blocked_roads"),
)
#: the Arrow type of a batch of 2D line strips (what ``rr.LineStrips2D`` takes ready-made)
STRIP_TYPE = rr.components.LineStrip2DBatch([np.zeros((2, 2), np.float32)]).as_arrow_array().type
#: the chunk size `rerun rrd stats` measures against (its object-store target): a big city's
#: building colours for a whole run would be one chunk of tens of MiB
CHUNK_BYTES = 2 << 20
#: flush the static rows by size only (the default 200 ms tick would make chunking depend on the wall clock)
BATCHER = dict(flush_tick=datetime.timedelta(days=365), flush_num_bytes=4 << 20, flush_num_rows=4096)


def _strips(points: np.ndarray, lengths: np.ndarray) -> pa.Array:
    """Many strips as one Arrow array: rerun's own converter takes a Python loop step per strip."""
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    inner = pa.FixedSizeListArray.from_arrays(
        pa.array(np.asarray(points, np.float32).ravel()), type=STRIP_TYPE.value_type
    )
    return pa.ListArray.from_arrays(pa.array(offsets), inner, type=STRIP_TYPE)


def _rings(points: np.ndarray, lengths: np.ndarray) -> pa.Array:
    """Each polygon (``lengths[i]`` rows of ``points`` in turn) as a strip back to its first point."""
    starts = np.cumsum(lengths) - lengths
    ring = lengths + 1
    ring_starts = np.cumsum(ring) - ring
    index = np.arange(ring.sum()) - np.repeat(ring_starts - starts, ring)
    index[ring_starts + lengths] = starts
    return _strips(points[index], ring)


def filled_polygons(footprints, area: np.ndarray, perimeter: np.ndarray) -> tuple[pa.Array, np.ndarray]:
    """One closed strip per polygon, at half scale about its centroid, with radius ≈ half the inradius.

    Drawn that thick, the strip covers a convex footprint from its centre to its edges: Rerun
    has no filled 2D polygon, and this keeps a building one strip (one colour) in one entity.
    """
    points, lengths = _ragged(footprints)
    first, last = np.cumsum(lengths) - lengths, np.cumsum(lengths) - 1
    repeated = (lengths > 1) & np.isclose(points[first], points[last]).all(axis=1)  # first point given twice
    keep = np.ones(len(points), bool)
    keep[last[repeated]] = False
    points, lengths = points[keep], lengths - repeated
    centre = np.repeat(np.add.reduceat(points, np.cumsum(lengths) - lengths) / lengths[:, None], lengths, axis=0)
    perimeter = np.asarray(perimeter, dtype=np.float64)
    ratio = np.divide(area, perimeter, out=np.zeros(len(lengths)), where=perimeter > 0)
    return _rings(centre + 0.5 * (points - centre), lengths), np.maximum(ratio, 0.3).astype(np.float32)


def closed(footprints) -> pa.Array:
    return _rings(*_ragged(footprints))


def _ragged(polygons) -> tuple[np.ndarray, np.ndarray]:
    """Polygons as all their points, (N, 2), and each one's point count."""
    lengths = np.array([len(p) for p in polygons], dtype=np.int64)
    return (np.concatenate(polygons).astype(np.float64) if len(lengths) else np.zeros((0, 2))), lengths


class _Series:
    """One temporal entity's rows since the start: times, cycles, payloads; ``sent`` of them are in the file."""

    def __init__(self, encode: Callable[[list], Any]) -> None:
        self.encode = encode  # payload rows -> the archetype's columns, one row each
        self.times: list[float] = []
        self.cycles: list[int] = []
        self.rows: list = []
        self.sent = 0
        self.rows_per_chunk = 0  # set at the first send, from the size of one encoded row

    def add(self, time: float, cycle: int, row: Any) -> None:
        self.times.append(float(time))
        self.cycles.append(int(cycle))
        self.rows.append(row)

    def send_pending(self, rec: rr.RecordingStream, entity: str) -> None:
        """The rows not yet sent, as one chunk, or as chunks of about ``CHUNK_BYTES`` when that is less."""
        start, end = self.sent, len(self.rows)
        self.sent = end
        if start == end:
            return
        if not self.rows_per_chunk:
            row_bytes = sum(c.as_arrow_array().nbytes for c in self.encode(self.rows[start : start + 1]))
            self.rows_per_chunk = max(1, CHUNK_BYTES // max(row_bytes, 1))
        for a in range(start, end, self.rows_per_chunk):
            b = min(a + self.rows_per_chunk, end)
            rec.send_columns(
                entity,
                indexes=[
                    rr.TimeColumn("sim_time", duration=self.times[a:b]),
                    rr.TimeColumn("cycle", sequence=self.cycles[a:b]),
                ],
                columns=self.encode(self.rows[a:b]),
            )


def _lengths(rows: list) -> list[int]:
    return [len(r) for r in rows]


def _scalars(rows: list[float]):
    return rr.Scalars.columns(scalars=np.asarray(rows, np.float64))


def _vectors(rows: list[np.ndarray]):
    """Several scalars per row (police α): one series per instance."""
    return rr.Scalars.columns(scalars=np.concatenate(rows)).partition(_lengths(rows))


def _texts(rows: list[tuple[str, str]]):
    return rr.TextLog.columns(text=[r[0] for r in rows], level=[r[1] for r in rows])


def _fieryness(rows: list[np.ndarray]):
    fier = np.concatenate(rows)
    return rr.LineStrips2D.columns(colors=FIERYNESS_COLOURS[fier]).partition(_lengths(rows))


def _blockades(rows: list[np.ndarray]):
    block = np.concatenate(rows)
    colours = np.repeat(np.asarray(BLOCKADE_COLOUR, np.uint8)[None], len(block), axis=0)
    colours[block <= 0, 3] = 0  # roads without debris are transparent
    return rr.LineStrips2D.columns(radii=np.maximum(block / 2, 0.2), colors=colours).partition(_lengths(rows))


def _agents(kind: int) -> Callable[[list], Any]:
    """Rows of (xy, hp, buried) of one kind's humans -> positions and colours by health."""

    def encode(rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]]):
        xy, hp, buried = (np.concatenate([r[j] for r in rows]) for j in range(3))
        if kind == 0:  # civilians: green when whole, red when near death
            s = np.clip(hp / HP_FULL, 0.0, 1.0)[:, None]
            colours = (KIND_COLOURS[0] * s + HURT * (1 - s)).astype(np.uint8)
        else:
            colours = np.repeat(KIND_COLOURS[kind][None], len(hp), axis=0)
        colours[buried, 3] = 140
        colours[hp <= 0] = DEAD
        return rr.Points2D.columns(positions=xy, colors=colours).partition([len(r[0]) for r in rows])

    return encode


#: an .rrd stream: a 12-byte header, then messages of a 16-byte header (kind, length: two
#: little-endian u64) and their payload; kind 0 ends the stream (its footer follows)
STREAM_HEADER_BYTES = 12
MESSAGE_HEADER = struct.Struct("<QQ")


class _Drain:
    """A pipe for Rerun's file writer, and a thread that copies what comes through it to ``path``.

    The first write that fails is kept in ``error`` (the sink raises it) and the file is cut back
    to the end of its last whole message, so that it reads back as a recording cut short; the
    thread reads on and drops the rest, so the writer at the other end never blocks or fails."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.error: OSError | None = None
        self._thread: threading.Thread | None = None
        self._seen = 0  # bytes come through the pipe
        self._written = 0  # of them, bytes in the file
        self._next = STREAM_HEADER_BYTES  # where the next message header starts
        self._header = b""  # the part of it seen so far
        self._ends: collections.deque[int] = collections.deque([STREAM_HEADER_BYTES])  # whole messages' ends
        self._ended = False
        self._out = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        self._folder = tempfile.mkdtemp(prefix="rescue_des-rrd-")
        self.pipe = os.path.join(self._folder, "pipe")
        try:
            os.mkfifo(self.pipe)
            # the reading end first: the writer's open (in ``rec.save``) then returns at once
            self._in = os.open(self.pipe, os.O_RDONLY | os.O_NONBLOCK)
        except BaseException:
            self._remove_pipe()
            os.close(self._out)
            raise
        with contextlib.suppress(AttributeError, OSError):  # Linux: fewer, larger reads
            import fcntl

            fcntl.fcntl(self._in, fcntl.F_SETPIPE_SZ, 1 << 20)

    @staticmethod
    def available() -> bool:
        return hasattr(os, "mkfifo")

    def start(self) -> None:
        """Once the writer has opened the pipe: copy until it closes it."""
        self._remove_pipe()  # both ends are open: the name is no longer needed
        os.set_blocking(self._in, True)
        self._thread = threading.Thread(target=self._copy, name=f"rrd drain {self.path.name}", daemon=True)
        self._thread.start()

    def _remove_pipe(self) -> None:
        with contextlib.suppress(OSError):
            os.unlink(self.pipe)
        with contextlib.suppress(OSError):
            os.rmdir(self._folder)

    def _copy(self) -> None:
        while data := os.read(self._in, 1 << 20):
            if self.error is not None:
                continue
            self._frame(data)
            view = memoryview(data)
            try:
                while view:
                    n = os.write(self._out, view)
                    self._written += n
                    view = view[n:]
            except OSError as exc:
                self.error = exc
                self._cut()

    def _frame(self, data: bytes) -> None:
        """Follow the message headers in ``data``, the next bytes of the stream."""
        start = self._seen
        self._seen += len(data)
        while not self._ended:
            at = self._next + len(self._header) - start  # where in ``data`` the header goes on
            if at >= len(data):
                return
            self._header += data[at : at + MESSAGE_HEADER.size - len(self._header)]
            if len(self._header) < MESSAGE_HEADER.size:
                return
            kind, length = MESSAGE_HEADER.unpack(self._header)
            self._header = b""
            if kind == 0:
                self._ended = True
                return
            self._next += MESSAGE_HEADER.size + length
            self._ends.append(self._next)

    def _cut(self) -> None:
        """The file back to the end of its last whole message (nothing, if its header is not whole)."""
        whole = 0
        while self._ends and self._ends[0] <= self._written:
            whole = self._ends.popleft()
        with contextlib.suppress(OSError):
            os.ftruncate(self._out, whole)

    def close(self) -> None:
        """After the writer has closed its end (``rec.disconnect``): the file complete and closed,
        or the write error raised."""
        if self._thread is not None:
            self._thread.join()
        os.close(self._in)
        try:
            os.close(self._out)
        except OSError as exc:
            self.error = self.error or exc
        if self.error is not None:
            raise self.error


class RerunSink:
    def __init__(self, path: str | Path, *, blueprint: bool = True, flush_seconds: float = 5.0) -> None:
        self.path = Path(path)
        self.blueprint = blueprint
        self.flush_seconds = flush_seconds
        self.rec: rr.RecordingStream | None = None

    # ---- framing --------------------------------------------------------------------------
    def start(self, meta: dict, prepared: PreparedCity, human_kind: np.ndarray, police_humans: np.ndarray) -> None:
        check_meta(meta)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.prepared = prepared
        self.human_kind = np.asarray(human_kind)
        self.police_humans = np.asarray(police_humans)
        self._kind_members = [np.flatnonzero(self.human_kind == k) for k in range(len(KIND_NAMES))]
        city = prepared.city
        self._road_strips = np.stack([city.node_xy[city.road_head], city.node_xy[city.road_tail]], axis=1).astype(
            np.float32
        )
        self._road_width = np.asarray(city.road_width, np.float32)
        self._recording_id = recording_id(meta)
        self._name = f"{meta['name']} seed {meta['seed']}"
        self._properties = rr.AnyValues(
            scenario=str(meta["name"]),
            seed=int(meta["seed"]),
            version=str(meta["version"]),
            cycles=int(meta["cycles"]),
            cycle_seconds=float(meta["cycle_seconds"]),
        )
        self._static, extent = self._static_rows()
        self._blueprint = None
        if self.blueprint:
            horizon = float(meta["cycles"]) * float(meta["cycle_seconds"])
            self._blueprint = make_blueprint(len(self.police_humans), extent, horizon)
        self._series: dict[str, _Series] = {}
        self._now = (0.0, 0)
        self._last_fieryness: np.ndarray | None = None
        self._last_block: np.ndarray | None = None
        self.rec, self._drain = self._open(self.path)
        self._last_flush = time.monotonic()

    def _open(self, path: Path) -> tuple[rr.RecordingStream, _Drain | None]:
        """A stream saving to ``path`` (through a ``_Drain`` where the platform has pipes) with the
        properties, the static city and the blueprint."""
        rec = rr.RecordingStream(
            APPLICATION_ID,
            recording_id=self._recording_id,
            send_properties=False,  # the default properties carry the wall-clock start time
            batcher_config=rr.ChunkBatcherConfig(**BATCHER),
        )
        drain = _Drain(path) if _Drain.available() else None
        if drain is None:
            rec.save(path)
        else:
            try:
                rec.save(drain.pipe)
            except BaseException:
                drain.close()
                raise
            drain.start()
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        rec.send_recording_name(self._name)
        rec.send_recording_start_time_nanos(EPOCH_NS)
        rec.send_property("rescue_des", self._properties)
        for entity, archetype in self._static:
            rec.log(entity, archetype, static=True)
        if self._blueprint is not None:
            rec.send_blueprint(self._blueprint)
        return rec, drain

    def _static_rows(self) -> tuple[list[tuple[str, Any]], tuple[float, float, float, float]]:
        """Geometry, labels and series styles, built once (converting 1,000s of strips is the slow part)."""
        city, prep = self.prepared.city, self.prepared
        out: list[tuple[str, Any]] = [
            (root, rr.Transform3D(scale=[1.0, -1.0, 1.0])) for root in ("city", "agents", "police")
        ]
        out.append(
            (
                "city/roads",
                rr.LineStrips2D(self._road_strips, radii=self._road_width / 2, colors=ROAD_COLOUR, draw_order=10.0),
            )
        )
        part = prep.path_partition[prep.paths.road_path] if len(prep.path_partition) else np.zeros(city.n_roads, int)
        part_colours = PALETTE[np.mod(part, len(PALETTE))].copy()
        part_colours[:, 3] = 150
        out.append(
            (
                "city/partitions",
                rr.LineStrips2D(
                    self._road_strips,
                    radii=self._road_width * 0.3,
                    colors=part_colours,
                    class_ids=part.astype(np.uint16),
                    draw_order=11.0,
                ),
            )
        )
        # blockade geometry never changes: per cycle only radii and colours are sent
        out.append(("city/blockades", rr.LineStrips2D(self._road_strips, draw_order=12.0)))
        strips, radii = filled_polygons(city.building_footprint, city.building_ground_area, city.building_perimeter)
        out.append(("city/buildings", rr.LineStrips2D(strips, radii=radii, draw_order=20.0)))
        out.append(
            (
                "city/building_outlines",
                rr.LineStrips2D(closed(city.building_footprint), radii=0.25, colors=[60, 50, 40, 255], draw_order=21.0),
            )
        )
        if len(city.refuges):
            out.append(
                (
                    "city/refuges",
                    rr.LineStrips2D(
                        closed([city.building_footprint[i] for i in city.refuges]),
                        radii=1.2,
                        colors=[0, 160, 60, 255],
                        labels=[f"refuge {int(i)}" for i in city.refuges],
                        draw_order=22.0,
                    ),
                )
            )
        police_of_human = {int(h): i for i, h in enumerate(self.police_humans)}
        for k, members in enumerate(self._kind_members):
            if not len(members):
                continue
            if k == 2:  # police forces: label by police index, as police/{i}
                labels = [f"PF {police_of_human.get(int(h), j)}" for j, h in enumerate(members)]
            else:
                labels = [f"{KIND_LABELS[k]} {j}" for j in range(len(members))]
            out.append(
                (
                    f"agents/{KIND_NAMES[k]}",
                    rr.Points2D.from_fields(
                        labels=labels, radii=KIND_RADII[k], show_labels=k != 0, draw_order=30.0 + k
                    ),
                )
            )
        alpha_lines = rr.SeriesLines(
            names=list(FEATURE_NAMES), colors=FEATURE_COLOURS[: len(FEATURE_NAMES)], widths=2.0
        )
        for i in range(len(self.police_humans)):
            colour = PALETTE[i % len(PALETTE)].copy()
            colour[3] = 220
            target_style = rr.LineStrips2D.from_fields(
                colors=colour, radii=float(self._road_width.max(initial=2.0)), draw_order=13.0
            )
            out.append((f"police/{i}/target", target_style))
            out.append((f"police/{i}/alpha", alpha_lines))
        for name, _ in SCORE_FIELDS:
            out.append((f"score/{name}", rr.SeriesLines(names=name.replace("_", " "), widths=2.0)))
        pts = np.concatenate([city.node_xy, *city.building_footprint]) if city.n_buildings else city.node_xy
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.03 * float(max(hi - lo))
        # the view shows the y-flipped coordinates
        return out, (float(lo[0] - pad), float(hi[0] + pad), float(-hi[1] - pad), float(-lo[1] + pad))

    def close(self, complete: bool) -> None:
        """The file complete with its footer, or the write that failed raised (``OSError``): then
        the file holds what was written before it, readable as a partial recording."""
        rec, drain = self.rec, self._drain
        if rec is None:
            return
        self.rec = None
        if not complete:
            self._add("log", _texts, *self._now, ("run stopped before its last cycle", "ERROR"))
        if not any(s.sent for s in self._series.values()):
            self._finish(rec, drain, complete)
            return
        # the streamed file has a chunk per entity per flush: write the whole run again, compact
        rec.disconnect()
        if drain is not None:
            drain.close()  # a streamed file that failed stays as it is: no copy on a full disk
        compact = self.path.with_name(self.path.name + ".compact")
        for s in self._series.values():
            s.sent = 0
        try:
            rec, drain = self._open(compact)
            self._finish(rec, drain, complete)
        except BaseException:
            compact.unlink(missing_ok=True)  # the streamed file, whole up to its last flush, is kept
            raise
        os.replace(compact, self.path)

    def _finish(self, rec: rr.RecordingStream, drain: _Drain | None, complete: bool) -> None:
        try:
            self._send_pending(rec)
            rec.send_property("outcome", rr.AnyValues(complete=bool(complete)))
            rec.flush()
        finally:
            rec.disconnect()  # writes the footer (a stream left open would be flushed at exit)
            if drain is not None:
                drain.close()

    def _check_written(self) -> None:
        """The write that failed in the drain, raised in the run (the sink's caller names the file)."""
        if self._drain is not None and self._drain.error is not None:
            raise self._drain.error

    def _send_pending(self, rec: rr.RecordingStream) -> None:
        for entity, series in self._series.items():
            series.send_pending(rec, entity)

    # ---- events ---------------------------------------------------------------------------
    def __call__(self, event: ev.Event) -> None:
        if self.rec is None:
            raise RuntimeError("RerunSink got an event before start() (or after close())")
        handler = _HANDLERS.get(type(event))
        if handler is None:
            return
        self._now = (float(event.time), int(event.cycle))
        handler(self, event)

    def _add(self, entity: str, encode: Callable[[list], Any], time: float, cycle: int, row: Any) -> None:
        series = self._series.get(entity)
        if series is None:
            series = self._series[entity] = _Series(encode)
        series.add(time, cycle, row)

    def _cycle_state(self, e: ev.CycleState) -> None:
        t, c = e.time, e.cycle
        # buildings and blockades get a row when they change: the viewer shows the latest row
        fier = np.clip(np.asarray(e.fieryness), 0, len(FIERYNESS_COLOURS) - 1).astype(np.uint8)
        if self._last_fieryness is None or not np.array_equal(fier, self._last_fieryness):
            self._add("city/buildings", _fieryness, t, c, fier)
            self._last_fieryness = fier
        block = np.array(e.block_width, np.float32)  # a copy: the row outlives the event
        if self._last_block is None or not np.array_equal(block, self._last_block):
            self._add("city/blockades", _blockades, t, c, block)
            self._last_block = block
        xy = np.asarray(e.human_xy, np.float32)
        hp = np.asarray(e.human_hp, np.float64)
        buried = np.asarray(e.human_buried) > 0
        for k, members in enumerate(self._kind_members):
            if len(members):  # fancy indexing copies
                self._add(f"agents/{KIND_NAMES[k]}", _AGENTS[k], t, c, (xy[members], hp[members], buried[members]))
        self._check_written()
        if time.monotonic() - self._last_flush >= self.flush_seconds:
            self._send_pending(self.rec)
            self.rec.flush(timeout_sec=0.0)  # hand the rows to the file: a kill loses at most flush_seconds
            self._last_flush = time.monotonic()

    def _score(self, e: ev.ScoreSample) -> None:
        for name, attr in SCORE_FIELDS:
            self._add(f"score/{name}", _scalars, e.time, e.cycle, float(getattr(e, attr)))

    def _targets(self, rows: list[np.ndarray]):
        """Rows of road indices -> the roads' strips."""
        return rr.LineStrips2D.columns(strips=self._road_strips[np.concatenate(rows)]).partition(_lengths(rows))

    def _decision(self, e: ev.Decision) -> None:
        paths = self.prepared.paths
        roads = paths.members(e.chosen_path) if 0 <= e.chosen_path < paths.n_paths else np.zeros(0, np.int64)
        self._add(f"police/{e.police_index}/target", self._targets, e.time, e.cycle, np.asarray(roads, np.int64))
        self._add(f"police/{e.police_index}/alpha", _vectors, e.time, e.cycle, np.asarray(e.alpha, np.float64))
        self._text(e, f"decisions/{e.police_index}")

    def _update(self, e: ev.CoefficientUpdate) -> None:
        self._add(f"police/{e.police_index}/alpha", _vectors, e.time, e.cycle, np.asarray(e.alpha_after, np.float64))
        self._text(e, f"decisions/{e.police_index}")

    def _text(self, e: ev.Event, entity: str = "log") -> None:
        line = describe(e)
        if line is not None:
            self._add(entity, _texts, e.time, e.cycle, (line.text, line.level))


_AGENTS = [_agents(k) for k in range(len(KIND_NAMES))]
_HANDLERS = {
    ev.CycleState: RerunSink._cycle_state,
    ev.ScoreSample: RerunSink._score,
    ev.Decision: RerunSink._decision,
    ev.CoefficientUpdate: RerunSink._update,
    ev.Earthquake: RerunSink._text,
    ev.Aftershock: RerunSink._text,
    ev.Ignition: RerunSink._text,
    ev.ScriptFired: RerunSink._text,
    ev.HumanDied: RerunSink._text,
}
