"""``rescue-des analyze``: the summary printed as tables, or as JSON, and the plots."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from rescue_des.analysis.plots import plot
from rescue_des.analysis.recording import load
from rescue_des.analysis.summary import summarize
from rescue_des.police.features import FEATURE_NAMES


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "–"
    if isinstance(x, float):
        return f"{x:.{digits}g}" if abs(x) < 1e4 else f"{x:.0f}"
    return str(x)


ALPHA_HEADERS = {
    "self_distance": "self",
    "refuge_distance": "refuge",
    "fire_distance": "fire",
    "ambulances": "amb",
    "fire_brigades": "fb",
    "police": "pol",
    "civilians": "civ",
    "requests": "req",
}


def _print_tables(summary: dict, console) -> None:
    from rich.table import Table

    head = Table(title=f"Recording {summary['file']}", show_header=False)
    head.add_column(style="bold")
    head.add_column()
    for k in ("scenario", "seed", "version", "cycles", "last_cycle", "partial", "decisions", "coefficient_updates"):
        head.add_row(k, _fmt(summary[k]))
    if summary["final"]:
        for k in ("score", "score_rsl21", "civilians_alive"):
            head.add_row(f"final {k}", _fmt(summary["final"][k], 4))
    console.print(head)

    pt = Table(title="Police")
    for col in ("PF", "agent", "dec.", "clears", "roads", "paths", "cycles/clear", "α upd.", "reward"):
        pt.add_column(col, justify="right")
    for p in summary["police"]:
        pt.add_row(
            _fmt(p["police_index"]),
            _fmt(p["agent"]),
            _fmt(p["decisions"]),
            _fmt(p["clear_steps"]),
            _fmt(p["roads_cleared"]),
            _fmt(p["paths_cleared"]),
            _fmt(p["mean_cycles_to_clear"]),
            _fmt(p["coefficient_updates"]),
            _fmt(p["reward"]["mean"]),
        )
    src = sorted({p["paths_cleared_from"] for p in summary["police"]})
    pt.caption = (
        f"clears: RoadCleared events; roads, paths: finished clearing (paths from {', '.join(src)}); reward: mean"
    )
    console.print(pt)

    at = Table(title="Final α")
    at.add_column("PF", justify="right")
    for feature in FEATURE_NAMES:
        at.add_column(ALPHA_HEADERS.get(feature, feature), justify="right")
    for p in summary["police"]:
        alpha = p["final_alpha"] or {}
        at.add_row(
            _fmt(p["police_index"]), *("–" if alpha.get(f) is None else f"{alpha[f]:.2f}" for f in FEATURE_NAMES)
        )
    sources = sorted({p["final_alpha_from"] for p in summary["police"] if p["final_alpha_from"]})
    at.caption = f"from {', '.join(sources) or 'nothing'}; " + ", ".join(
        ALPHA_HEADERS[f] + "=" + f for f in FEATURE_NAMES
    )
    console.print(at)

    _print_sensitivity(summary["decision_sensitivity"], console)

    mt = Table(title="Messages")
    statuses = list(dict.fromkeys(s for v in summary["messages"].values() for s in v["status"] if s != "delivered"))
    for col in ("channel", "sent", "delivered", "dropped", "lost receivers", *statuses):
        mt.add_column(col.replace("_", " "), justify="left" if col == "channel" else "right")
    for ch, v in summary["messages"].items():
        mt.add_row(
            ch,
            str(v["sent"]),
            str(v["delivered"]),
            str(v["dropped"]),
            str(v["lost_receivers"]),
            *(str(v["status"].get(s, 0)) for s in statuses),
        )
    if any(v["lost_receivers"] for v in summary["messages"].values()):
        mt.caption = (
            "dropped = messages not delivered + receivers that lost a delivered message, "
            "so delivered + dropped can differ from sent"
        )
    console.print(mt)


def _print_sensitivity(sens: dict, console) -> None:
    """What the police's choices turned on (``analysis.sensitivity``): a row per feature."""
    from rich.table import Table

    left_out = ", ".join(
        f"{sens[k]} {k.replace('_', ' ')}" for k in ("single_candidate", "not_greedy", "unreadable") if sens[k]
    )
    if not sens["scored"]:
        if sens["decisions"]:
            console.print(
                f"What the choices turned on: no decision of {sens['decisions']} could be scored ({left_out})"
            )
        return
    st = Table(title="What the choices turned on")
    for col in ("feature", "differs", "median spread", "α×5 changes", "α×0.05 changes"):
        st.add_column(col, justify="left" if col == "feature" else "right")
    for name, f in sens["features"].items():
        st.add_row(
            name,
            f"{100 * f['differs']:.0f} %",
            f"{f['median_spread']:.2f}",
            *(f"{100 * f['changed'][k]:.0f} %" for k in ("x5", "x0.05")),
        )
    st.caption = (
        f"{sens['scored']} of {sens['decisions']} decisions, median {sens['median_candidates']:g} recorded candidates"
        + (f" (left out: {left_out})" if left_out else "")
        + f"; a need feature differs in {100 * sens['needs_differ']:.0f} %"
        + "; differs: the feature is not the same for every candidate; changes: another candidate would have been "
        "chosen with that feature's α so scaled (a lower bound: only the recorded top candidates count)"
    )
    console.print(st)


def main(path: str | Path, as_json: bool = False, plots: Path | None = None) -> int:
    """``rescue-des analyze``: print the summary (rich tables, or one JSON object), maybe write plots.

    Raises ``RecordingError`` for a missing, empty or non-MCAP file (the CLI exits 2 on it);
    returns 0 otherwise, also for a partial recording (it says how far it goes).
    """
    from rich.console import Console

    rec = load(path)
    summary = summarize(rec)
    note = f"partial recording: read up to cycle {rec.last_cycle} ({rec.partial_reason})" if rec.partial else ""
    written = plot(rec, plots) if plots is not None else []
    if as_json:
        if written:
            summary["plots"] = [str(p) for p in written]
        print(json.dumps(summary, allow_nan=False))
        if note:
            print(note, file=sys.stderr)
        return 0
    console = Console()
    _print_tables(summary, console)
    if note:
        console.print(note, style="yellow", markup=False, highlight=False)
    for p in written:
        console.print(f"wrote {p}")
    return 0
