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
- ``police/{i}/alpha/{f}``  Scalars T, SeriesLines S: α_f used at each Decision, after each update
- ``score/{legacy, rsl21, humans_alive, civilians_alive, hp_ratio, building_ratio, burning,
  burnt, blocked_roads}``   Scalars T per ScoreSample, SeriesLines S
- ``decisions/{i}``         TextLog T: Decision and CoefficientUpdate of police i
- ``log``                   TextLog T: earthquake, aftershock, ignition, script, deaths

The map is logged in metres with y up: ``city``, ``agents`` and ``police`` carry a static
Transform3D that flips y for the 2D view (Rerun's 2D y axis points down).

Reproducible: the recording id comes from scenario and seed, the wall-clock timelines are off,
the start time is the fixed epoch, and the chunk batcher flushes on size and every
``flush_cycles`` cycles, never on its wall-clock tick, so the same run gives the same chunk data
(row and chunk ids, being TUIDs, differ). The flushes also bound what a killed run loses: the
``.rrd`` then has no footer but its chunks read back (``RrdReader(path).stream()``).
"""

from __future__ import annotations

import datetime
from pathlib import Path

import numpy as np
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
LEVELS = {"DEBUG": rr.TextLogLevel.DEBUG, "INFO": rr.TextLogLevel.INFO, "WARN": rr.TextLogLevel.WARN}
#: flush chunks by size only (the default 200 ms tick would make chunking depend on the wall clock)
BATCHER = dict(flush_tick=datetime.timedelta(days=365), flush_num_bytes=4 << 20, flush_num_rows=4096)


def filled_polygons(footprints, area: np.ndarray, perimeter: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """One closed strip per polygon, at half scale about its centroid, with radius ≈ half the inradius.

    Drawn that thick, the strip covers a convex footprint from its centre to its edges: Rerun
    has no filled 2D polygon, and this keeps a building one strip (one colour) in one entity.
    """
    strips = []
    for poly in footprints:
        p = np.asarray(poly, dtype=np.float64)
        if len(p) > 1 and np.allclose(p[0], p[-1]):
            p = p[:-1]
        c = p.mean(axis=0)
        q = c + 0.5 * (p - c)
        strips.append(np.vstack([q, q[:1]]).astype(np.float32))
    perimeter = np.asarray(perimeter, dtype=np.float64)
    ratio = np.divide(area, perimeter, out=np.zeros(len(strips)), where=perimeter > 0)
    return strips, np.maximum(ratio, 0.3).astype(np.float32)


def closed(footprints) -> list[np.ndarray]:
    return [np.vstack([np.asarray(p), np.asarray(p)[:1]]).astype(np.float32) for p in footprints]


class RerunSink:
    def __init__(self, path: str | Path, *, blueprint: bool = True, flush_cycles: int = 30) -> None:
        self.path = Path(path)
        self.blueprint = blueprint
        self.flush_cycles = flush_cycles
        self.rec: rr.RecordingStream | None = None
        self._now: tuple[float, int] | None = None

    # ---- framing --------------------------------------------------------------------------
    def start(self, meta: dict, prepared: PreparedCity, human_kind: np.ndarray, police_humans: np.ndarray) -> None:
        check_meta(meta)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        rec = rr.RecordingStream(
            APPLICATION_ID,
            recording_id=recording_id(meta),
            send_properties=False,  # the default properties carry the wall-clock start time
            batcher_config=rr.ChunkBatcherConfig(**BATCHER),
        )
        rec.save(self.path)
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        rec.send_recording_name(f"{meta['name']} seed {meta['seed']}")
        rec.send_recording_start_time_nanos(EPOCH_NS)
        rec.send_property(
            "rescue_des",
            rr.AnyValues(
                scenario=str(meta["name"]),
                seed=int(meta["seed"]),
                version=str(meta["version"]),
                cycles=int(meta["cycles"]),
                cycle_seconds=float(meta["cycle_seconds"]),
            ),
        )
        self.rec = rec
        self.prepared = prepared
        self.human_kind = np.asarray(human_kind)
        self.police_humans = np.asarray(police_humans)
        self._kind_members = [np.flatnonzero(self.human_kind == k) for k in range(len(KIND_NAMES))]
        city = prepared.city
        self._road_strips = np.stack([city.node_xy[city.road_head], city.node_xy[city.road_tail]], axis=1).astype(
            np.float32
        )
        self._road_width = np.asarray(city.road_width, np.float32)
        self._now = None
        self._series: dict[str, tuple[list[float], list[int], list[float]]] = {}
        self._agent_rows: dict[int, list[tuple[float, int, np.ndarray, np.ndarray]]] = {}
        self._last_fieryness: np.ndarray | None = None
        self._last_block: np.ndarray | None = None
        self._last_flush_cycle = 0
        extent = self._log_static(meta)
        if self.blueprint:
            horizon = float(meta["cycles"]) * float(meta["cycle_seconds"])
            rec.send_blueprint(make_blueprint(len(self.police_humans), extent, horizon))

    def _log_static(self, meta: dict) -> tuple[float, float, float, float]:
        rec, city, prep = self.rec, self.prepared.city, self.prepared
        for root in ("city", "agents", "police"):
            rec.log(root, rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        rec.log(
            "city/roads",
            rr.LineStrips2D(self._road_strips, radii=self._road_width / 2, colors=ROAD_COLOUR, draw_order=10.0),
            static=True,
        )
        part = prep.path_partition[prep.paths.road_path] if len(prep.path_partition) else np.zeros(city.n_roads, int)
        part_colours = PALETTE[np.mod(part, len(PALETTE))].copy()
        part_colours[:, 3] = 150
        rec.log(
            "city/partitions",
            rr.LineStrips2D(
                self._road_strips,
                radii=self._road_width * 0.3,
                colors=part_colours,
                class_ids=part.astype(np.uint16),
                draw_order=11.0,
            ),
            static=True,
        )
        # blockade geometry never changes: per cycle only radii and colours are sent
        rec.log("city/blockades", rr.LineStrips2D(self._road_strips, draw_order=12.0), static=True)
        strips, radii = filled_polygons(city.building_footprint, city.building_ground_area, city.building_perimeter)
        rec.log("city/buildings", rr.LineStrips2D(strips, radii=radii, draw_order=20.0), static=True)
        rec.log(
            "city/building_outlines",
            rr.LineStrips2D(closed(city.building_footprint), radii=0.25, colors=[60, 50, 40, 255], draw_order=21.0),
            static=True,
        )
        if len(city.refuges):
            rec.log(
                "city/refuges",
                rr.LineStrips2D(
                    closed([city.building_footprint[i] for i in city.refuges]),
                    radii=1.2,
                    colors=[0, 160, 60, 255],
                    labels=[f"refuge {int(i)}" for i in city.refuges],
                    draw_order=22.0,
                ),
                static=True,
            )
        police_of_human = {int(h): i for i, h in enumerate(self.police_humans)}
        for k, members in enumerate(self._kind_members):
            if not len(members):
                continue
            if k == 2:  # police forces: label by police index, as police/{i}
                labels = [f"PF {police_of_human.get(int(h), j)}" for j, h in enumerate(members)]
            else:
                labels = [f"{KIND_LABELS[k]} {j}" for j in range(len(members))]
            rec.log(
                f"agents/{KIND_NAMES[k]}",
                rr.Points2D.from_fields(labels=labels, radii=KIND_RADII[k], show_labels=k != 0, draw_order=30.0 + k),
                static=True,
            )
        for i in range(len(self.police_humans)):
            colour = PALETTE[i % len(PALETTE)].copy()
            colour[3] = 220
            rec.log(
                f"police/{i}/target",
                rr.LineStrips2D.from_fields(
                    colors=colour, radii=float(self._road_width.max(initial=2.0)), draw_order=13.0
                ),
                static=True,
            )
            for f, name in enumerate(FEATURE_NAMES):
                rec.log(
                    f"police/{i}/alpha/{name}",
                    rr.SeriesLines(names=name, colors=FEATURE_COLOURS[f], widths=2.0),
                    static=True,
                )
        for name, _ in SCORE_FIELDS:
            rec.log(f"score/{name}", rr.SeriesLines(names=name.replace("_", " "), widths=2.0), static=True)
        pts = np.concatenate([city.node_xy, *city.building_footprint]) if city.n_buildings else city.node_xy
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.03 * float(max(hi - lo))
        # the view shows the y-flipped coordinates
        return (float(lo[0] - pad), float(hi[0] + pad), float(-hi[1] - pad), float(-lo[1] + pad))

    def close(self, complete: bool) -> None:
        rec = self.rec
        if rec is None:
            return
        if not complete:
            rec.log("log", rr.TextLog("run stopped before its last cycle", level=rr.TextLogLevel.ERROR))
        self._send_series()
        rec.send_property("outcome", rr.AnyValues(complete=bool(complete)))
        rec.flush()
        rec.disconnect()  # writes the footer
        self.rec = None

    # ---- events ---------------------------------------------------------------------------
    def _at(self, event: ev.Event) -> None:
        now = (event.time, event.cycle)
        if now != self._now:
            self.rec.set_time("sim_time", duration=float(event.time))
            self.rec.set_time("cycle", sequence=int(event.cycle))
            self._now = now

    def __call__(self, event: ev.Event) -> None:
        if self.rec is None:
            raise RuntimeError("RerunSink got an event before start() (or after close())")
        handler = _HANDLERS.get(type(event))
        if handler is None:
            return
        self._at(event)
        handler(self, event)

    def _cycle_state(self, e: ev.CycleState) -> None:
        rec = self.rec
        fier = np.clip(np.asarray(e.fieryness, np.int64), 0, len(FIERYNESS_COLOURS) - 1)
        # buildings and blockades are logged when they change: the viewer shows the latest row
        if self._last_fieryness is None or not np.array_equal(fier, self._last_fieryness):
            rec.log("city/buildings", rr.LineStrips2D.from_fields(colors=FIERYNESS_COLOURS[fier]))
            self._last_fieryness = fier
        block = np.asarray(e.block_width, np.float32)
        if self._last_block is None or not np.array_equal(block, self._last_block):
            colours = np.repeat(np.asarray(BLOCKADE_COLOUR, np.uint8)[None], len(block), axis=0)
            colours[block <= 0, 3] = 0
            rec.log(
                "city/blockades",
                rr.LineStrips2D.from_fields(radii=np.maximum(block / 2, 0.2), colors=colours),
            )
            self._last_block = block
        xy = np.asarray(e.human_xy, np.float32)
        hp = np.asarray(e.human_hp, np.float64)
        buried = np.asarray(e.human_buried) > 0
        for k, members in enumerate(self._kind_members):
            if not len(members):
                continue
            h = hp[members]
            if k == 0:  # civilians: green when whole, red when near death
                s = np.clip(h / HP_FULL, 0.0, 1.0)[:, None]
                colours = (KIND_COLOURS[0] * s + HURT * (1 - s)).astype(np.uint8)
            else:
                colours = np.repeat(KIND_COLOURS[k][None], len(members), axis=0)
            colours[buried[members], 3] = 140
            colours[h <= 0] = DEAD
            self._agent_rows.setdefault(k, []).append((float(e.time), int(e.cycle), xy[members], colours))
        if e.cycle - self._last_flush_cycle >= self.flush_cycles:
            self._send_series()
            rec.flush(timeout_sec=0.0)  # hand the batched rows to the file: a kill loses at most flush_cycles
            self._last_flush_cycle = e.cycle

    def _series_point(self, entity: str, e: ev.Event, value: float) -> None:
        """Scalars are buffered and sent as columns (one call per series per flush, not per value)."""
        times, cycles, values = self._series.setdefault(entity, ([], [], []))
        times.append(float(e.time))
        cycles.append(int(e.cycle))
        values.append(float(value))

    def _send_series(self) -> None:
        """Send the buffered per-cycle rows as columns: one call per entity per flush."""
        for k, rows in self._agent_rows.items():
            if rows:
                self.rec.send_columns(
                    f"agents/{KIND_NAMES[k]}",
                    indexes=[
                        rr.TimeColumn("sim_time", duration=[r[0] for r in rows]),
                        rr.TimeColumn("cycle", sequence=[r[1] for r in rows]),
                    ],
                    columns=rr.Points2D.columns(
                        positions=np.concatenate([r[2] for r in rows]), colors=np.concatenate([r[3] for r in rows])
                    ).partition([len(r[2]) for r in rows]),
                )
        self._agent_rows = {}
        for entity, (times, cycles, values) in self._series.items():
            if values:
                self.rec.send_columns(
                    entity,
                    indexes=[rr.TimeColumn("sim_time", duration=times), rr.TimeColumn("cycle", sequence=cycles)],
                    columns=rr.Scalars.columns(scalars=values),
                )
        self._series = {}

    def _score(self, e: ev.ScoreSample) -> None:
        for name, attr in SCORE_FIELDS:
            self._series_point(f"score/{name}", e, getattr(e, attr))

    def _alpha(self, e: ev.Event, police: int, alpha) -> None:
        for name, a in zip(FEATURE_NAMES, alpha, strict=False):
            self._series_point(f"police/{police}/alpha/{name}", e, a)

    def _decision(self, e: ev.Decision) -> None:
        paths = self.prepared.paths
        roads = paths.members(e.chosen_path) if 0 <= e.chosen_path < paths.n_paths else np.zeros(0, np.int64)
        self.rec.log(f"police/{e.police_index}/target", rr.LineStrips2D.from_fields(strips=self._road_strips[roads]))
        self._alpha(e, e.police_index, e.alpha)
        self._text(e, f"decisions/{e.police_index}")

    def _update(self, e: ev.CoefficientUpdate) -> None:
        self._alpha(e, e.police_index, e.alpha_after)
        self._text(e, f"decisions/{e.police_index}")

    def _text(self, e: ev.Event, entity: str = "log") -> None:
        line = describe(e)
        if line is not None:
            self.rec.log(entity, rr.TextLog(line.text, level=LEVELS.get(line.level, rr.TextLogLevel.INFO)))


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
