"""A recording's summary: per police, the messages, the score (``analysis.summarize``, ``analyze --json``)."""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from rescue_des.analysis.recording import MESSAGE_STATUSES, SCORE_COLUMNS, Recording, as_recording
from rescue_des.analysis.sensitivity import decision_rows, decision_sensitivity
from rescue_des.errors import RecordingError
from rescue_des.police.features import FEATURE_NAMES


def column_values(table: pa.Table, name: str) -> np.ndarray:
    return table.column(name).to_numpy(zero_copy_only=False)


def _num(x: Any) -> Any:
    """JSON-safe numbers: numpy scalars to Python, NaN/inf to None."""
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _stats(values: list[float]) -> dict[str, Any]:
    v = np.asarray([x for x in values if isinstance(x, int | float) and not isinstance(x, bool)], float)
    v = v[np.isfinite(v)]
    if not len(v):
        return {"count": 0, "mean": None, "min": None, "max": None}
    return {"count": len(v), "mean": float(v.mean()), "min": float(v.min()), "max": float(v.max())}


def police_ids(rec: Recording) -> tuple[list[int | None], dict[int, int]]:
    """Police indices to report (every police the metadata counts, plus any seen) and agent -> index."""
    agent_to_police: dict[int, int] = {}
    for table in (rec.decisions, rec.coefficients):
        if table.num_rows:
            for a, p in zip(column_values(table, "agent"), column_values(table, "police_index"), strict=True):
                agent_to_police.setdefault(int(a), int(p))
    seen = set(agent_to_police.values())
    n = rec.metadata.get("police")
    ids: list[int | None] = sorted(seen | set(range(n if isinstance(n, int) else 0)))
    return ids, agent_to_police


def _police_summary(rec: Recording, road_path: np.ndarray | None) -> list[dict]:
    ids, agent_to_police = police_ids(rec)
    police_agent = {p: a for a, p in agent_to_police.items()}
    dec = rec.decisions.select(["time", "cycle", "agent", "police_index", "chosen_path", "reason"]).to_pylist()
    coef = rec.coefficients.to_pylist()
    clears = rec.events_of("RoadCleared").to_pylist()
    by_police: dict[Any, dict[str, list]] = defaultdict(lambda: {"dec": [], "coef": [], "clear": []})
    for d in dec:
        by_police[d["police_index"]]["dec"].append(d)
    for c in coef:
        by_police[c["police_index"]]["coef"].append(c)
    for c in clears:
        p = agent_to_police.get(c["agent"])
        by_police[p if p is not None else f"agent {c['agent']}"]["clear"].append(c)
    keys: list[Any] = list(ids) + sorted(k for k in by_police if isinstance(k, str))
    out = []
    for key in keys:
        grp = by_police[key]
        decs = sorted(grp["dec"], key=lambda d: d["time"])
        clr = sorted(grp["clear"], key=lambda c: c["time"])
        finished = [c for c in clr if c["remaining_m2"] is not None and c["remaining_m2"] <= 0]
        # decisions: time from each to the last RoadCleared before the next one (else to the next one)
        durations, between, completed_paths = [], [], set()
        clear_t = np.asarray([c["time"] for c in clr], float)
        for i, d in enumerate(decs):
            nxt = decs[i + 1] if i + 1 < len(decs) else None
            lo = np.searchsorted(clear_t, d["time"], side="left")
            hi = np.searchsorted(clear_t, nxt["time"], side="left") if nxt else len(clr)
            window = clr[lo:hi]
            if nxt is not None:
                between.append(nxt["cycle"] - d["cycle"])
            if window:
                durations.append(window[-1]["cycle"] - d["cycle"])
            elif nxt is not None:
                durations.append(nxt["cycle"] - d["cycle"])
            done = [c for c in window if c["remaining_m2"] is not None and c["remaining_m2"] <= 0]
            if road_path is not None:
                done = [c for c in done if 0 <= c["road"] < len(road_path) and road_path[c["road"]] == d["chosen_path"]]
            if done:
                completed_paths.add(d["chosen_path"])
        if road_path is not None:
            paths = {int(road_path[c["road"]]) for c in finished if 0 <= c["road"] < len(road_path)}
            paths_cleared, source = len(paths), "city"
        else:
            paths_cleared, source = len(completed_paths), "decisions"
        if grp["coef"]:
            alpha, alpha_source = sorted(grp["coef"], key=lambda c: c["time"])[-1]["alpha_after"], "coefficients"
        elif decs:
            alpha = rec.decisions.filter(pc.equal(rec.decisions.column("police_index"), key)).column("alpha")
            alpha, alpha_source = alpha[-1].as_py(), "decisions"
        else:
            alpha, alpha_source = None, None
        rewards = [c.get("signal_reward") for c in grp["coef"]]
        signal_keys = [k for k in (grp["coef"][0] if grp["coef"] else {}) if k.startswith("signal_")]
        out.append(
            {
                "police_index": key if isinstance(key, int) else None,
                "agent": police_agent.get(key) if isinstance(key, int) else int(key.split()[1]),
                "decisions": len(decs),
                "reasons": dict(Counter(d["reason"] for d in decs)),
                "coefficient_updates": len(grp["coef"]),
                "clear_steps": len(clr),
                "cleared_m2": float(sum(c["cleared_m2"] or 0.0 for c in clr)),
                "roads_cleared": len({c["road"] for c in finished}),
                "paths_cleared": paths_cleared,
                "paths_cleared_from": source,
                "decisions_completed": len(completed_paths),
                "mean_cycles_to_clear": float(np.mean(durations)) if durations else None,
                "mean_cycles_between_decisions": float(np.mean(between)) if between else None,
                "final_alpha": None if alpha is None else dict(zip(FEATURE_NAMES, map(_num, alpha), strict=False)),
                "final_alpha_from": alpha_source,
                "reward": _stats(rewards),
                "signals": {k.removeprefix("signal_"): _stats([c.get(k) for c in grp["coef"]]) for k in signal_keys},
            }
        )
    return out


def message_summary(rec: Recording) -> dict[str, dict]:
    out: dict[str, dict] = {}
    m = rec.messages
    if not m.num_rows:
        return out
    rows = m.select(["channel", "status", "receivers", "lost"]).to_pylist()
    for channel in sorted({r["channel"] for r in rows}):
        mine = [r for r in rows if r["channel"] == channel]
        status = Counter(r["status"] for r in mine)
        lost = sum(r["lost"] or 0 for r in mine)
        not_delivered = sum(n for s, n in status.items() if s != "delivered")
        out[channel] = {
            "sent": len(mine),
            "delivered": status.get("delivered", 0),
            "dropped": not_delivered + lost,
            "not_delivered": not_delivered,
            "lost_receivers": lost,
            "receivers": sum(r["receivers"] or 0 for r in mine),
            "status": {
                s: status[s] for s in (*MESSAGE_STATUSES, *sorted(set(status) - set(MESSAGE_STATUSES))) if s in status
            },
        }
    return out


def summarize(rec: Recording | str | Path, city: Any = None) -> dict:
    """The figures of one recording (a ``Recording`` or the path of one) as a JSON-ready dict (what
    ``--json`` prints). ``TypeError`` when ``rec`` or ``city`` is neither of what they may be;
    ``RecordingError`` when ``city`` has not as many roads as the recorded map.

    Per police (``police``, a list by police index):

    * ``decisions`` and their ``reasons``; ``coefficient_updates``.
    * ``clear_steps``: RoadCleared events (one per clearing action); ``cleared_m2`` their sum;
      ``roads_cleared``: distinct roads this police finished (a RoadCleared with
      ``remaining_m2 == 0``).
    * ``paths_cleared``: distinct paths holding a road this police finished, when the road → path
      map is known (``paths_cleared_from: "city"``: from ``city`` — a City, PreparedCity or Paths
      — or rebuilt from the recorded scenario); otherwise (``"decisions"``) the distinct chosen
      paths of decisions after which the police finished a road before its next decision.
      ``decisions_completed`` counts those paths with the city's check when it is known.
    * ``mean_cycles_to_clear``: mean over decisions of the cycles from a decision to the last
      RoadCleared of that police before its next decision or, with none, to the next decision
      (the last decision counts only if a RoadCleared follows it).
      ``mean_cycles_between_decisions``: from each decision to the next.
    * ``final_alpha`` (feature name -> α): the last CoefficientUpdate's ``alpha_after``, else the
      last Decision's ``alpha`` (``final_alpha_from`` says which).
    * ``reward``: count/mean/min/max of ``signals.reward`` over the CoefficientUpdates (count 0
      and None without any).
    * ``signals``: the same statistics for every numeric learning signal (BELBIC's ``EC``, ...).

    ``messages`` per channel: ``sent`` (every Message record: each message once, when its fate is
    known, refused ones included), ``delivered`` (status delivered), ``dropped`` = messages not
    delivered (any other status) + receivers in reach that missed a delivered one (``lost``; so
    ``dropped`` mixes messages and receptions), and the ``status`` counts.
    ``score``: the curve as columns ``cycle, score, score_rsl21, civilians_alive``; ``final``: its
    last row. ``rows``: rows per table. ``decision_sensitivity``: how often each feature told the
    candidates apart and how often α × 5 or × 0.05 on it would have changed the choice
    (``analysis.sensitivity``).
    """
    rec = as_recording(rec, "summarize")
    road_path = _road_path_of(city, rec) if city is not None else rec.road_path()
    score = {c: [_num(v) for v in rec.score.column(c).to_pylist()] for c in SCORE_COLUMNS}
    final = {c: score[c][-1] for c in SCORE_COLUMNS} if rec.score.num_rows else None
    police = _police_summary(rec, road_path)
    rewards = (
        rec.coefficients.column("signal_reward").to_pylist() if "signal_reward" in rec.coefficients.column_names else []
    )
    meta = rec.metadata
    return {
        "file": str(rec.path),
        "scenario": meta.get("scenario"),
        "seed": meta.get("seed"),
        "version": meta.get("version"),
        "cycles": meta.get("cycles"),
        "last_cycle": rec.last_cycle,
        "partial": rec.partial,
        "partial_reason": rec.partial_reason,
        "complete": rec.complete,
        "rows": {name: t.num_rows for name, t in rec.tables.items()},
        "event_counts": dict(Counter(rec.events.column("kind").to_pylist())) if rec.events.num_rows else {},
        "police": police,
        "decisions": rec.decisions.num_rows,
        "coefficient_updates": rec.coefficients.num_rows,
        "reward": _stats(rewards),
        "signals": {
            k.removeprefix("signal_"): _stats(rec.coefficients.column(k).to_pylist())
            for k in rec.coefficients.column_names
            if k.startswith("signal_")
        },
        "score": score,
        "final": final,
        "messages": message_summary(rec),
        "decision_sensitivity": decision_sensitivity(decision_rows(rec.decisions)),
    }


def _road_path_of(city: Any, rec: Recording) -> np.ndarray:
    """The road -> path map of a City, PreparedCity or Paths (anything with their attributes)."""
    if hasattr(city, "road_path"):  # Paths
        road_path = city.road_path
    elif hasattr(getattr(city, "paths", None), "road_path"):  # PreparedCity
        road_path = city.paths.road_path
    elif all(hasattr(city, a) for a in ("n_nodes", "road_head", "road_tail")):  # City
        from rescue_des.city.paths import build_paths

        road_path = build_paths(city.n_nodes, city.road_head, city.road_tail).road_path
    else:
        road_path = None
    road_path = None if road_path is None else np.asarray(road_path)
    if road_path is None or road_path.ndim != 1 or not np.issubdtype(road_path.dtype, np.integer):
        raise TypeError(
            "summarize: city: expected a City, PreparedCity or Paths of the recorded map "
            f"(or None: rebuilt from the recording's scenario), got {type(city).__name__}"
        )
    roads = rec.metadata.get("roads")
    if roads is not None and len(road_path) != roads:
        raise RecordingError(
            f"summarize: the city given has {len(road_path)} roads, the recorded map {roads} "
            "(metadata 'roads'); expected the city of the run",
            path=rec.path,
        )
    return road_path
