"""A recording's PNGs: score, α per police, messages, decisions (``analysis.plot``)."""

from __future__ import annotations

import math
import os
from collections import Counter
from pathlib import Path

import numpy as np

from rescue_des.analysis.recording import MESSAGE_STATUSES, Recording, as_recording
from rescue_des.analysis.summary import column_values, message_summary, police_ids
from rescue_des.atomic import check_output_folder, save_figure
from rescue_des.police.features import FEATURE_NAMES

FEATURE_COLORS = ("#1f77b4", "#ff7f0e", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf")
STATUS_COLORS = {
    "delivered": "#2ca02c",
    "failed": "#d62728",
    "over_budget": "#ff7f0e",
    "channel_down": "#7f7f7f",
    "no_receiver": "#bcbd22",
    "lost receivers": "#9467bd",
}


def _figure(width: float, height: float):
    from matplotlib.figure import Figure  # no pyplot: no global backend, Agg canvas on savefig

    return Figure(figsize=(width, height), dpi=110, layout="constrained")


def _title(rec: Recording, what: str) -> str:
    m = rec.metadata
    head = f"{what} — {m.get('scenario', '?')}, seed {m.get('seed', '?')}"
    return head + (f"  (partial: up to cycle {rec.last_cycle})" if rec.partial else "")


def _empty(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=12, color="#555555")
    ax.set_xticks([])
    ax.set_yticks([])


def _save(fig, ax, rec: Recording, what: str, path: Path) -> Path:
    """Title the chart with the run's name and write it atomically."""
    ax.set_title(_title(rec, what))
    save_figure(fig, path)
    return path


def _label_bars(ax, xlabel: str, ylabel: str, legend_title: str) -> None:
    """Axis names, a light horizontal grid and the legend outside on the right, for the stacked
    bar charts (messages, decisions)."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(title=legend_title, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def _plot_score(rec: Recording, path: Path) -> Path:
    fig = _figure(10, 5)
    ax = fig.add_subplot()
    if rec.score.num_rows:
        cyc = column_values(rec.score, "cycle")
        ax.plot(cyc, column_values(rec.score, "score"), color="#1f77b4", lw=2, label="score (legacy)")
        ax.plot(cyc, column_values(rec.score, "score_rsl21"), color="#ff7f0e", lw=2, label="score (RSL21)")
        ax.set_xlabel("cycle")
        ax.set_ylabel("score")
        ax.grid(alpha=0.3)
        ax2 = ax.twinx()
        ax2.plot(
            cyc, column_values(rec.score, "civilians_alive"), color="#2ca02c", lw=1.5, ls="--", label="civilians alive"
        )
        ax2.set_ylabel("civilians alive")
        civ = column_values(rec.score, "civilians_alive").astype(float)
        ax2.set_ylim(0, max(np.nanmax(civ), 1) * 1.12)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        fig.legend(h1 + h2, l1 + l2, loc="outside lower center", ncols=3)
        top = np.nanmax(np.r_[column_values(rec.score, "score"), column_values(rec.score, "score_rsl21")].astype(float))
        ax.set_ylim(0, max(top, 1) * 1.12)
        ax.set_xlim(cyc.min(), max(cyc.max(), cyc.min() + 1))
    else:
        _empty(ax, "no score samples recorded")
    return _save(fig, ax, rec, "Score per cycle", path)


def _alpha_series(rec: Recording) -> tuple[dict[int, tuple[np.ndarray, np.ndarray]], str]:
    """police index -> (cycles, α (n, 8)): from its CoefficientUpdates if any, else its Decisions."""
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    first_decision: dict[int, int] = {}
    t = rec.decisions
    if t.num_rows:
        pol, cyc = column_values(t, "police_index"), column_values(t, "cycle")
        alpha = np.column_stack([column_values(t, f"alpha_{f}") for f in FEATURE_NAMES]).astype(float)
        for p in np.unique(pol):
            sel = np.flatnonzero(pol == p)
            out[int(p)] = (cyc[sel], alpha[sel])
            first_decision[int(p)] = int(cyc[sel].min())
    t = rec.coefficients
    learned = set()
    if t.num_rows:
        pol, cyc = column_values(t, "police_index"), column_values(t, "cycle")
        before = np.column_stack([column_values(t, f"alpha_before_{f}") for f in FEATURE_NAMES]).astype(float)
        after = np.column_stack([column_values(t, f"alpha_after_{f}") for f in FEATURE_NAMES]).astype(float)
        for p in np.unique(pol):
            sel = np.flatnonzero(pol == p)
            start = min(int(cyc[sel[0]]), first_decision.get(int(p), int(cyc[sel[0]])))
            out[int(p)] = (np.r_[start, cyc[sel]], np.vstack([before[sel[0]], after[sel]]))
            learned.add(int(p))
    if not out:
        return out, ""
    if len(learned) == len(out):
        return out, "the coefficient updates"
    if learned:
        return out, "the coefficient updates (the decisions for police without any)"
    return out, "the decisions (no coefficient updates recorded)"


def _plot_alpha(rec: Recording, path: Path) -> Path:
    series, source = _alpha_series(rec)
    n = max(len(series), 1)
    ncols = n if n <= 3 else 2 if n == 4 else min(5, math.ceil(n / 2)) if n <= 10 else 5
    nrows = math.ceil(n / ncols)
    fig = _figure(max(3.6 * ncols + 2.2, 10), 2.9 * nrows + 1.0 if series else 5)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    last = max([rec.last_cycle, *(int(c.max()) for c, _ in series.values())])
    for ax, (p, (cyc, alpha)) in zip(axes.flat, sorted(series.items()), strict=False):
        x = np.r_[cyc, max(last, cyc[-1])]  # hold the last α to the end of the recording
        for j, feature in enumerate(FEATURE_NAMES):
            # equal α are common: wide solid lines under narrow dashed ones keep both visible
            style = {"lw": 4.0 - 0.4 * j, "ls": "-" if j < 4 else (0, (4, 2)), "alpha": 0.9}
            ax.step(x, np.r_[alpha[:, j], alpha[-1, j]], where="post", color=FEATURE_COLORS[j], label=feature, **style)
        ax.set_title(f"PF {p}", fontsize=11)
        ax.grid(alpha=0.3)
        ax.margins(y=0.08)
    for i, ax in enumerate(axes.flat):
        if i >= len(series) and series:
            ax.set_visible(False)
            above = axes.flat[i - ncols] if i - ncols >= 0 else None
            if above is not None:  # the axes above is now the lowest of its column
                above.xaxis.set_tick_params(labelbottom=True)
                above.set_xlabel("cycle")
        elif not series:
            _empty(ax, "no decisions or coefficient updates recorded")
    for ax in axes[-1]:
        ax.set_xlabel("cycle")
    for ax in axes[:, 0]:
        ax.set_ylabel("α (coefficient)")
    if series:
        handles, labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside right center", title="feature c_i")
    title = _title(rec, "Coefficients α per police") + (f"\nα as recorded in {source}" if source else "")
    fig.suptitle(title, fontsize=13)
    save_figure(fig, path)
    return path


def _plot_messages(rec: Recording, path: Path) -> Path:
    fig = _figure(10, 5)
    ax = fig.add_subplot()
    summary = message_summary(rec)
    if summary:
        channels = list(summary)
        statuses = [
            s
            for s in (*MESSAGE_STATUSES, *sorted({s for v in summary.values() for s in v["status"]}))
            if any(s in v["status"] for v in summary.values())
        ]
        statuses = list(dict.fromkeys(statuses))
        x = np.arange(len(channels))
        bottom = np.zeros(len(channels))
        for s in statuses:
            h = np.array([summary[c]["status"].get(s, 0) for c in channels], float)
            bars = ax.bar(x, h, 0.55, bottom=bottom, label=s.replace("_", " "), color=STATUS_COLORS.get(s))
            ax.bar_label(bars, labels=[f"{int(v)}" if v else "" for v in h], label_type="center", fontsize=9)
            bottom += h
        lost = np.array([summary[c]["lost_receivers"] for c in channels], float)
        if lost.any():
            ax.bar(x + 0.34, lost, 0.12, label="lost receivers (of delivered)", color=STATUS_COLORS["lost receivers"])
            for xi, v in zip(x, lost, strict=True):
                if v:
                    ax.text(xi + 0.34, v, f"{int(v)}", ha="center", va="bottom", fontsize=9)
        ax.set_ylim(top=max(bottom.max(), lost.max()) * 1.08 or 1)
        ax.set_xticks(x, [f"{c}\n({summary[c]['sent']} sent)" for c in channels])
        ax.set_xlim(-0.8, len(channels) - 0.2)
        _label_bars(ax, "channel", "messages", "status")
    else:
        _empty(ax, "no messages recorded")
    return _save(fig, ax, rec, "Messages per channel, by status", path)


def _plot_decisions(rec: Recording, path: Path) -> Path:
    from matplotlib.ticker import MaxNLocator

    fig = _figure(10, 5)
    ax = fig.add_subplot()
    t = rec.decisions
    if t.num_rows:
        ids, _ = police_ids(rec)
        police = [p for p in ids if p is not None]
        pol = column_values(t, "police_index")
        reasons = t.column("reason").to_pylist()
        kinds = [k for k, _ in Counter(reasons).most_common()]
        x = np.arange(len(police))
        bottom = np.zeros(len(police))
        for k in kinds:
            h = np.array(
                [sum(1 for pp, r in zip(pol, reasons, strict=True) if pp == p and r == k) for p in police], float
            )
            ax.bar(x, h, 0.7, bottom=bottom, label=k.replace("_", " "))
            bottom += h
        for xi, v in zip(x, bottom, strict=True):
            ax.text(xi, v, f"{int(v)}", ha="center", va="bottom", fontsize=9)
        ax.set_xticks(x, [f"PF {p}" for p in police])
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylim(top=max(bottom.max() * 1.1, 1))
        _label_bars(ax, "police", "decisions", "reason")
    else:
        _empty(ax, "no decisions recorded")
    return _save(fig, ax, rec, "Decisions per police, by reason", path)


def plot(rec: Recording | str | Path, out_dir: str | Path) -> list[Path]:
    """Write score.png, alpha.png, messages.png, decisions.png into ``out_dir`` (made if need be);
    their paths. ``rec`` is a ``Recording`` or the path of one. ``OutputError`` when ``out_dir``
    is a file (or under one) or cannot be written; ``TypeError`` when an argument is neither."""
    rec = as_recording(rec, "plot")
    if not isinstance(out_dir, str | os.PathLike):
        raise TypeError(f"plot: out_dir: expected the path of a folder, got {type(out_dir).__name__}")
    out = check_output_folder(out_dir, "plot folder")
    return [
        _plot_score(rec, out / "score.png"),
        _plot_alpha(rec, out / "alpha.png"),
        _plot_messages(rec, out / "messages.png"),
        _plot_decisions(rec, out / "decisions.png"),
    ]
