"""Shared by the sinks: one human-readable line per narrative event, and the per-cycle summary.

``describe`` gives the same text to Rerun's TextLog and MCAP's ``/log``; ``cycle_summary`` is
what MCAP keeps of a ``CycleState`` (its arrays go to Rerun only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rescue_des import events as ev
from rescue_des.hazards.collapse import passable
from rescue_des.police.features import FEATURE_NAMES

DEBUG, INFO, WARN, ERROR = "DEBUG", "INFO", "WARN", "ERROR"
#: foxglove.LogLevel numbers
FOXGLOVE_LEVEL = {DEBUG: 1, INFO: 2, WARN: 3, ERROR: 4}
N_FIERYNESS = 9  # 0 unburnt, 1-3 burning, 4 water damage, 5-7 extinguished, 8 burnt out
TOP_IN_TEXT = 3  # candidates spelled out in a decision's text


@dataclass(frozen=True)
class LogLine:
    level: str  # DEBUG | INFO | WARN | ERROR
    source: str  # "police/3", "world", "script"
    text: str


def _num(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}g}" if math.isfinite(x) else str(x)


def _vec(xs, digits: int = 3) -> str:
    return "[" + ", ".join(_num(float(x), digits) for x in xs) + "]"


def _named(xs, digits: int = 3) -> str:
    return ", ".join(f"{n}={_num(float(x), digits)}" for n, x in zip(FEATURE_NAMES, xs, strict=False))


def _list(xs, limit: int = 12) -> str:
    xs = list(xs)
    head = ", ".join(str(x) for x in xs[:limit])
    return head + (f", … (+{len(xs) - limit})" if len(xs) > limit else "")


def why_over_runner_up(e: ev.Decision, top: int = 3) -> str | None:
    """What the choice turned on: the margin over the best other recorded candidate and the
    features that made it, each as αᵢ · (cᵢ chosen − cᵢ other), largest first ("over path 12 by
    +0.84: requests +5, self_distance −2.1"); None with a single candidate."""
    others = [(v, p, f) for p, v, f in zip(e.candidates, e.values, e.features, strict=False) if p != e.chosen_path]
    mine = next((f for p, f in zip(e.candidates, e.features, strict=False) if p == e.chosen_path), None)
    if not others or mine is None:
        return None
    value, path, feats = max(others, key=lambda o: o[0])
    part = np.asarray(e.alpha, float) * (np.asarray(mine, float) - np.asarray(feats, float))
    order = [i for i in np.argsort(-np.abs(part), kind="stable")[:top] if abs(part[i]) > 1e-9]
    terms = ", ".join(f"{FEATURE_NAMES[i]} {float(part[i]):+.3g}" for i in order) or "a tie, taken by path order"
    return f"over path {path} by {e.value - value:+.3g}: {terms}"


def describe_decision(e: ev.Decision) -> str:
    lines = [
        f"PF {e.police_index} (human {e.agent}) → path {e.chosen_path}  V={_num(e.value, 4)}  [{e.reason}]",
        f"  α = {_vec(e.alpha)}",
    ]
    why = why_over_runner_up(e)
    if why is not None:
        lines.append(f"  {why}")
    for path, value, feats in list(zip(e.candidates, e.values, e.features, strict=False))[:TOP_IN_TEXT]:
        mark = "*" if path == e.chosen_path else " "
        lines.append(f" {mark} path {path}: V={_num(value, 4)}  {_named(feats)}")
    if len(e.candidates) > TOP_IN_TEXT:
        lines.append(f"   … {len(e.candidates) - TOP_IN_TEXT} more candidates")
    return "\n".join(lines)


def describe_update(e: ev.CoefficientUpdate) -> str:
    before, after = np.asarray(e.alpha_before, float), np.asarray(e.alpha_after, float)
    changed = [
        f"{n}: {_num(b)}→{_num(a)}"
        for n, b, a in zip(FEATURE_NAMES, before, after, strict=False)
        if not (b == a or (math.isnan(b) and math.isnan(a)))
    ]
    signals = ", ".join(f"{k}={_num(float(v)) if isinstance(v, int | float) else v}" for k, v in e.signals.items())
    return (
        f"PF {e.police_index} α update ({e.method}): " + ("; ".join(changed) if changed else "no change") + "\n"
        f"  before {_vec(before)}\n  after  {_vec(after)}" + (f"\n  signals: {signals}" if signals else "")
    )


def describe(event: ev.Event) -> LogLine | None:
    """A log line for the events a person reads as a story; None for the rest (states, messages, moves)."""
    match event:
        case ev.Decision():
            return LogLine(INFO, f"police/{event.police_index}", describe_decision(event))
        case ev.CoefficientUpdate():
            return LogLine(INFO, f"police/{event.police_index}", describe_update(event))
        case ev.Earthquake():
            return LogLine(
                WARN,
                "world",
                f"Earthquake intensity {_num(event.intensity)}: {event.damaged_buildings} buildings damaged, "
                f"{event.blocked_roads} roads blocked, {event.buried_humans} humans buried",
            )
        case ev.Aftershock():
            return LogLine(
                WARN,
                "world",
                f"Aftershock intensity {_num(event.intensity)}: {event.damaged_buildings} buildings damaged, "
                f"{event.new_blocked_roads} roads newly blocked",
            )
        case ev.Ignition():
            return LogLine(INFO, "world", f"Ignition ({event.cause}): buildings {_list(event.buildings)}")
        case ev.ScriptFired():
            detail = ", ".join(f"{k}={v}" for k, v in event.detail.items())
            level = WARN if "error" in event.detail else INFO
            return LogLine(level, "script", f"Script {event.action}: {detail}")
        case ev.HumanDied():
            return LogLine(WARN, "world", f"{event.kind_of_human} {event.human} died ({event.cause})")
    return None


def cycle_summary(
    event: ev.CycleState, road_width: np.ndarray, passage_width: float, lanes: np.ndarray | None = None
) -> dict:
    """The JSON-sized digest of a CycleState: counts per fieryness, blockades, humans (impassable
    by the run's own rule, ``collapse.passable``)."""
    fier = np.asarray(event.fieryness)
    counts = np.bincount(np.clip(fier.astype(np.int64), 0, N_FIERYNESS - 1), minlength=N_FIERYNESS)
    block = np.asarray(event.block_width, dtype=float)
    debris = block > 0
    impassable = ~passable(road_width, block, passage_width, lanes)
    temp = np.asarray(event.temperature, dtype=float)
    hp = np.asarray(event.human_hp)
    return {
        "kind": "CycleSummary",
        "time": float(event.time),
        "cycle": int(event.cycle),
        "fieryness_counts": [int(c) for c in counts],
        "burning": int(counts[1:4].sum()),
        "burnt": int(counts[8]),
        "max_temperature": float(temp.max()) if len(temp) else 0.0,
        "mean_temperature": float(temp.mean()) if len(temp) else 0.0,
        "roads_with_debris": int(debris.sum()),
        "impassable_roads": int(impassable.sum()),
        "block_width_total": float(block.sum()),
        "humans_alive": int(np.count_nonzero(hp > 0)),
        "humans_buried": int(np.count_nonzero(np.asarray(event.human_buried) > 0)),
    }
