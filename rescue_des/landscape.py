"""The α landscape: a family of *fixed* coefficient vectors, each run on the same seeds.

Before any learner runs, a researcher wants to know whether there is anything to learn on a
map: how far apart do sensible and less sensible orderings of the roads land? Every row is a
police setting held fixed for a whole run — an α vector for every police, a learner's final α
per police (a coefficient store), or a reference (uniform, expert, police standing still,
police clearing in random order, the same disasters with no debris on the roads: the bound on
what any clearing order could win, and clairvoyant uniform police that decide on the world's
true state: what knowing everything is worth to the same rule) — and every row meets the same
disasters (the same seeds), so
a row's score is compared with uniform's seed by seed: the paired difference with its 95 %
interval (Student t on the differences) and the paired t-test's p. Uniform's decisions are
logged with its runs (``choices``), and every row with an α is scored on them: the share of
uniform's choices its α would have changed (``choices_changed``), which tells a row that chose
as uniform did from one that chose otherwise to no effect.

Seeds are the chain seeds of the scenario's seed (``seeding.chain_seed``) numbered from
``seed_start``: a second landscape with another start meets fresh disasters, which is how a
row picked as the best is checked without the luck of its selection.

Finished runs are appended to ``runs.jsonl`` in the output folder as they complete, one JSON
record a line, so an interrupted landscape goes on with ``resume`` where it stopped. Resuming
reads every line back and refuses, naming the line, one that is not a run's record; only a cut
last line (a write interrupted by Ctrl-C, a crash or a full disk) is taken for a run not done,
and is run again. A write that fails (a full disk) is undone back to the last whole line, so what
is already there stays readable.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rescue_des.atomic import save_figure, write_json_atomic, write_text_atomic
from rescue_des.errors import OutputError, RescueDesError, read_input
from rescue_des.json_input import MAX_JSON_BYTES, figure_problem, is_figure, loads, read_json, shown
from rescue_des.police.features import FEATURE_NAMES, N_FEATURES
from rescue_des.police.learners.fixed import EXPERT_ALPHA
from rescue_des.scenario import Scenario
from rescue_des.seeding import chain_seed

if TYPE_CHECKING:
    from rescue_des.analysis.sensitivity import ScoredDecisions

REFERENCE = "uniform"
NO_DEBRIS = "no debris (bound)"
CLAIRVOYANT = "clairvoyant (α = 1 on the true state)"
RANDOM_FAMILY_SEED = 2006  # the log-uniform rows of the default family are the same everywhere
RANDOM_ROWS = 12
SHORT = ("self", "refuge", "fire", "AT", "FB", "PF", "civ", "req")  # short feature names for row names
# an α component of an α file is at most this: the default family spans 0.05-10 and only the ratios
# of the α matter, so a larger one is a mistake, and Σ αᵢ cᵢ of much larger ones overflows
MAX_ALPHA = 1e6
RUN_FIELDS = ("key", "score", "civilians_alive", "humans_alive", "burnt_buildings")  # what a table reads back


@dataclass(frozen=True)
class Row:
    """One police setting of the landscape, held fixed for a run."""

    name: str
    police: str  # the run's police mode: fixed | uniform | expert | none
    alpha: tuple[float, ...] | None = None  # one α for every police (police "fixed")
    per_police: dict[str, tuple[float, ...]] | None = None  # α per police index (from a store)
    changes: dict = field(default_factory=dict)  # scenario keys changed for this row (random order)
    kind: str = "alpha"  # alpha | store | reference

    def coefficients(self) -> dict | None:
        if self.per_police is not None:
            return {"method": "fixed", "police": {k: {"alpha": list(a)} for k, a in self.per_police.items()}}
        if self.alpha is not None:
            return {"method": "fixed", "alpha": list(self.alpha)}
        return None

    def shown_alpha(self) -> list[float] | None:
        """The α of the row (the mean over police for a store), for tables and plots."""
        if self.per_police:
            return np.mean(np.array(list(self.per_police.values())), axis=0).round(4).tolist()
        if self.alpha is not None:
            return list(self.alpha)
        if self.police == "uniform":
            return [1.0] * N_FEATURES
        if self.police == "expert":
            return list(EXPERT_ALPHA)
        return None


def reference_rows() -> list[Row]:
    return [
        Row("uniform", "uniform", kind="reference"),
        Row("expert", "expert", kind="reference"),
        Row("police standing still", "none", kind="reference"),
        Row(
            "random order",
            "uniform",
            changes={"police.policy": "epsilon_greedy", "police.epsilon": 1.0},
            kind="reference",
        ),
        # the same disasters with no debris on any road: what the best possible clearing (every
        # road open from the start) would score; its gap over uniform bounds what any order can win
        Row(NO_DEBRIS, "uniform", changes={"disaster.debris": False}, kind="reference"),
        # uniform police that decide on the world's true state instead of their belief: what
        # knowing every blockade, fire and victim is worth to the same rule (not an order)
        Row(CLAIRVOYANT, "uniform", changes={"police.knowledge": "truth"}, kind="reference"),
    ]


def default_family() -> list[Row]:
    """Every αᵢ ×5 and ×0.05; distance-only, counts-only, each feature alone; twelve log-uniform
    random vectors in [0.1, 10] (a fixed seed, so every map meets the same family)."""
    rows: list[Row] = []
    for i in range(N_FEATURES):
        for factor in (5.0, 0.05):
            alpha = [1.0] * N_FEATURES
            alpha[i] = factor
            rows.append(Row(f"{SHORT[i]} ×{factor:g}", "fixed", tuple(alpha)))
    rows.append(Row("distance only", "fixed", (1.0, 1.0, 1.0) + (0.0,) * 5))
    rows.append(Row("counts only", "fixed", (0.0, 0.0, 0.0) + (1.0,) * 5))
    for i in range(N_FEATURES):
        alpha = [0.0] * N_FEATURES
        alpha[i] = 1.0
        rows.append(Row(f"{SHORT[i]} only", "fixed", tuple(alpha)))
    rng = np.random.default_rng(RANDOM_FAMILY_SEED)
    for k in range(RANDOM_ROWS):
        alpha = np.exp(rng.uniform(np.log(0.1), np.log(10.0), N_FEATURES)).round(3)
        rows.append(Row(f"random α {k + 1}", "fixed", tuple(float(a) for a in alpha)))
    return rows


def read_alpha_file(path: str | Path) -> list[Row]:
    """Rows from a JSON list of ``{"name": ..., "alpha": [8 numbers]}`` (0 <= α <= ``MAX_ALPHA``,
    not all 0)."""
    path = Path(path)
    raw = read_input(path, RescueDesError, max_bytes=MAX_JSON_BYTES)
    data = read_json(raw, RescueDesError, path, 'expected a list of {"name": ..., "alpha": [8 numbers]}')
    if not isinstance(data, list) or not data:
        raise RescueDesError('expected a non-empty JSON list of {"name": ..., "alpha": [8 numbers]}', path=path)
    rows, names = [], set()
    reference_names = {r.name for r in reference_rows()}
    for k, entry in enumerate(data):
        if not isinstance(entry, dict):
            raise RescueDesError(f"[{k}]: expected an object with 'name' and 'alpha'", path=path)
        unknown = set(entry) - {"name", "alpha"}
        if unknown:
            raise RescueDesError(f"[{k}].{sorted(unknown)[0]}: unknown key (expected 'name' and 'alpha')", path=path)
        name = entry.get("name")
        if not isinstance(name, str) or not name.strip():
            raise RescueDesError(f"[{k}].name: expected a non-empty string", path=path)
        if name in names:
            raise RescueDesError(f"[{k}].name: {name!r} appears twice", path=path)
        if name in reference_names:
            raise RescueDesError(f"[{k}].name: {name!r} is a reference row's name; give your row another", path=path)
        names.add(name)
        alpha = entry.get("alpha")
        if not isinstance(alpha, list) or len(alpha) != N_FEATURES:
            got = f"{len(alpha)} values" if isinstance(alpha, list) else type(alpha).__name__
            raise RescueDesError(
                f"[{k}].alpha: expected a list of {N_FEATURES} numbers ({', '.join(FEATURE_NAMES)}), got {got}",
                path=path,
            )
        for i, a in enumerate(alpha):
            if not is_figure(a) or not 0 <= a <= MAX_ALPHA:
                raise RescueDesError(
                    f"[{k}].alpha[{i}]: expected a finite number >= 0 and <= {MAX_ALPHA:g}, got {shown(a)}", path=path
                )
        if not any(alpha):
            raise RescueDesError(f"[{k}].alpha: every α is 0; at least one must be > 0", path=path)
        rows.append(Row(name, "fixed", tuple(float(a) for a in alpha)))
    return rows


def store_rows(paths: Sequence[str | Path]) -> list[Row]:
    """Coefficient stores (e.g. learners' final α) as rows: each police keeps its own α, fixed.
    Each is named by as much of its path as tells it from the others (two chains'
    ``coefficients/run-015.json`` become ``…/prl_γ0.05/coefficients/run-015`` and the like)."""
    stores = [_store_alpha(p) for p in paths]
    depth = max((len(Path(p).resolve().parts) for p in paths), default=1)
    for parts in range(1, depth + 1):
        names = [f"store {_path_tail(p, parts)} ({method})" for p, (_, method) in zip(paths, stores, strict=True)]
        if len(set(names)) == len(names):
            break  # else (the same file twice) _with_reference refuses the repeated name
    return [
        Row(name, "fixed", per_police=per_police, kind="store")
        for name, (per_police, _) in zip(names, stores, strict=True)
    ]


def store_row(path: str | Path) -> Row:
    """One coefficient store as a row, named by its file."""
    return store_rows([path])[0]


def _store_alpha(path: str | Path) -> tuple[dict[str, tuple[float, ...]], str]:
    """(α per police, method) of a coefficient store."""
    from rescue_des.police.coefficients import load_coefficients

    store = load_coefficients(path)
    per_police = {str(k): tuple(float(a) for a in v["alpha"]) for k, v in store["police"].items()}
    if not per_police:
        raise RescueDesError("key 'police': the store holds no police", path=path)
    return per_police, store["method"]


def _path_tail(path: str | Path, parts: int) -> str:
    return "/".join(Path(path).resolve().with_suffix("").parts[-parts:])


def landscape_seeds(scenario: Scenario, n: int, start: int = 1) -> list[int]:
    return [chain_seed(scenario.run.seed, k) for k in range(start, start + n)]


@dataclass(frozen=True)
class Cell:
    """One run of the landscape: a row on a seed."""

    scenario: Scenario
    row: Row
    seed: int
    cycles: int | None

    @property
    def key(self) -> str:
        """What makes two runs the same run (a resumed landscape reuses a run only if it matches:
        the scenario's content too, so that an edited scenario of the same name runs anew)."""
        what = [self.scenario.name, self.cycles or self.scenario.run.cycles, self.row.name, self.row.shown_alpha()]
        return json.dumps([*what, self.row.changes, self.seed, self.scenario.content_sha256()], sort_keys=True)


def run_cell(cell: Cell) -> dict:
    """The run of one cell (top level, so process pools and Dask can ship it); Ctrl-C stops it at
    the end of a cycle (the runner's handler)."""
    from rescue_des.runner import run

    scen = cell.scenario.with_changes(**cell.row.changes) if cell.row.changes else cell.scenario
    choices: list[list] = []
    sinks = [_ChoiceLog(choices)] if cell.row.name == REFERENCE else []
    r = run(
        scen,
        seed=cell.seed,
        cycles=cell.cycles,
        police=cell.row.police,
        coefficients=cell.row.coefficients(),
        sinks=sinks,
    )
    extra = {"choices": choices} if sinks else {}
    return {
        "key": cell.key,
        "row": cell.row.name,
        "seed": cell.seed,
        "score": r.score,
        "civilians_alive": r.civilians_alive,
        "humans_alive": r.humans_alive,
        "burnt_buildings": r.burnt_buildings,
        "blocked_roads_end": r.blocked_roads_end,
        "decisions": r.decisions,
        "digest": r.digest,
        "wall_s": r.wall_s,
        **extra,
    }


class _ChoiceLog:
    """Uniform's decisions as ``[police index, chosen path, candidates, features]``: every other
    row's α is scored on them (``choices_changed``, ``analysis.sensitivity.changed_by``)."""

    def __init__(self, out: list[list]) -> None:
        self.out = out

    def __call__(self, event) -> None:
        if event.kind == "Decision":
            self.out.append(
                [event.police_index, event.chosen_path, list(event.candidates), [list(f) for f in event.features]]
            )


class UniformChoices:
    """Uniform's logged choices read once (``analysis.sensitivity.ScoredDecisions``), all
    together and per police, for every row's ``choices_changed``."""

    def __init__(self, choices: Sequence[list]) -> None:
        ones = [1.0] * N_FEATURES
        self.decisions = [
            {"alpha": ones, "chosen_path": c[1], "candidates": c[2], "features": c[3], "police_index": c[0]}
            for c in choices
            if isinstance(c, list) and len(c) == 4
        ]
        self._scored: dict[str | None, ScoredDecisions] = {}

    def scored(self, police: str | None = None) -> ScoredDecisions:
        """The decisions of one police (``None``: all of them), read on first use."""
        from rescue_des.analysis.sensitivity import ScoredDecisions  # analysis is loaded only where it is used

        if police not in self._scored:
            mine = [d for d in self.decisions if police is None or str(d["police_index"]) == police]
            self._scored[police] = ScoredDecisions(mine)
        return self._scored[police]


def choices_changed(row: Row, choices: UniformChoices) -> float | None:
    """The share of uniform's recorded choices that ``row``'s α would have changed (None for a
    row without an α, or with no choices logged: a run log of an earlier version)."""
    from rescue_des.analysis.sensitivity import changed_by, changed_count

    alpha = row.shown_alpha()
    if alpha is None or row.changes or not choices.decisions:
        return None
    if row.per_police:  # a store: each police's own α on its own decisions
        mine = {index: choices.scored(str(index)) for index in row.per_police}
        scored = sum(d.counts["scored"] for d in mine.values())
        changed = sum(changed_count(d, np.asarray(row.per_police[i], float)) for i, d in mine.items())
        return changed / scored if scored else None
    return changed_by(choices.scored(), alpha)["changed"]


def paired_interval(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Mean of a − b, its 95 % interval (t on the differences) and the paired t-test's p."""
    from scipy import stats

    d = np.asarray(a, float) - np.asarray(b, float)
    mean = float(d.mean())
    if len(d) < 2:
        return mean, float("nan"), float("nan"), float("nan")
    sd = float(d.std(ddof=1))
    if sd == 0:
        return mean, mean, mean, (1.0 if mean == 0 else 0.0)
    half = float(stats.t.ppf(0.975, len(d) - 1)) * sd / math.sqrt(len(d))
    p = float(stats.ttest_rel(a, b).pvalue)
    return mean, mean - half, mean + half, p


def summarize(
    rows: Sequence[Row], seeds: Sequence[int], done: dict[str, dict], scenario: Scenario, cycles: int | None = None
) -> dict:
    """Per row: its runs in seed order, mean and sd, and the paired comparison with uniform."""
    table = []
    by_row = {}
    for row in rows:
        runs = [done[Cell(scenario, row, s, cycles).key] for s in seeds]
        by_row[row.name] = runs
    base = [r["score"] for r in by_row[REFERENCE]]
    choices = UniformChoices([c for r in by_row[REFERENCE] for c in (r.get("choices") or [])])
    for row in rows:
        runs = by_row[row.name]
        scores = [r["score"] for r in runs]
        diff, lo, hi, p = paired_interval(scores, base) if row.name != REFERENCE else (0.0, 0.0, 0.0, float("nan"))
        table.append(
            {
                "name": row.name,
                "kind": row.kind,
                "police": row.police,
                "alpha": row.shown_alpha(),
                "changes": row.changes,
                "scores": scores,
                "mean": float(np.mean(scores)),
                "sd": float(np.std(scores, ddof=1)) if len(scores) > 1 else 0.0,
                "diff_vs_uniform": diff,
                "ci_low": lo,
                "ci_high": hi,
                "p": p,
                "civilians_alive": float(np.mean([r["civilians_alive"] for r in runs])),
                "humans_alive": float(np.mean([r["humans_alive"] for r in runs])),
                "burnt_buildings": float(np.mean([r["burnt_buildings"] for r in runs])),
                "choices_changed": choices_changed(row, choices) if row.name != REFERENCE else None,
            }
        )
    table.sort(key=lambda t: -t["mean"])
    fixed = [t for t in table if t["kind"] != "reference" or t["name"] in ("uniform", "expert")]
    return {
        "scenario": scenario.name,
        "seeds": list(seeds),
        "rows": table,
        "spread": float(max(t["mean"] for t in fixed) - min(t["mean"] for t in fixed)),
        "best": fixed[0]["name"],
        "worst": fixed[-1]["name"],
    }


def percent(share: float | None) -> str:
    """A share as a whole percentage, blank when unknown (a row logged before it was counted)."""
    return "" if share is None else f"{100 * share:.0f} %"


def _num(x: float | None, fmt: str = "+.2f") -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def row_cells(t: dict, alpha_fmt: str = "g") -> tuple[str, str, str]:
    """A summary row's α, paired interval and p as table cells (blank where a row has none)."""
    alpha = " ".join(format(a, alpha_fmt) for a in t["alpha"]) if t["alpha"] else "—"
    interval = (
        "" if t["name"] == REFERENCE else f"{_num(t['diff_vs_uniform'])} [{_num(t['ci_low'])}, {_num(t['ci_high'])}]"
    )
    return alpha, interval, _num(t["p"], ".3g")


def markdown(summary: dict) -> str:
    lines = [
        f"# α landscape on {summary['scenario']}: {len(summary['seeds'])} seeds, paired against uniform",
        "",
        "| rank | row | α (self, refuge, fire, AT, FB, PF, civ, req) | mean score | sd | paired diff vs uniform "
        "[95 % interval] | p | civilians alive | humans alive | buildings burnt | uniform's choices changed |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for k, t in enumerate(summary["rows"], start=1):
        alpha, interval, p = row_cells(t)
        lines.append(
            f"| {k} | {t['name']} | {alpha} | {t['mean']:.2f} | {t['sd']:.2f} | {interval} | {p} | "
            f"{t['civilians_alive']:.1f} | {t['humans_alive']:.1f} | {t['burnt_buildings']:.1f} | "
            f"{percent(t.get('choices_changed'))} |"
        )
    lines += [
        "",
        f"Spread of the fixed rows (uniform, expert and every α; not the other references): "
        f"{summary['spread']:.2f} points, best {summary['best']!r}, worst {summary['worst']!r}.",
        "Uniform's choices changed: the share of uniform's decisions (pooled over the seeds) in which the "
        "row's α would have taken another of the recorded top candidates (analysis.sensitivity.changed_by).",
    ]
    return "\n".join(lines) + "\n"


def plot(summary: dict, out: str | Path) -> Path:
    """Paired difference against uniform with its 95 % interval, one bar per row, sorted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = sorted(summary["rows"], key=lambda t: t["diff_vs_uniform"])
    fig, ax = plt.subplots(figsize=(9, 0.24 * len(rows) + 1.6), dpi=110)
    y = np.arange(len(rows))
    diff = np.array([t["diff_vs_uniform"] for t in rows], dtype=float)
    lo = np.array([np.nan if t["ci_low"] is None else t["ci_low"] for t in rows], dtype=float)
    hi = np.array([np.nan if t["ci_high"] is None else t["ci_high"] for t in rows], dtype=float)
    colors = [
        "tab:orange" if t["kind"] == "reference" else ("tab:green" if t["kind"] == "store" else "tab:blue")
        for t in rows
    ]
    err = np.vstack([np.nan_to_num(diff - lo), np.nan_to_num(hi - diff)])
    ax.errorbar(diff, y, xerr=err, fmt="none", ecolor="0.5", lw=1)
    ax.scatter(diff, y, c=colors, zorder=3, s=18)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_yticks(y, [f"{t['name']}  ({t['mean']:.1f}{_changed_label(t)})" for t in rows], fontsize=7)
    ax.set_xlabel(
        "paired score difference against uniform α (95 % interval)\n"
        "in brackets: the mean score; the share of uniform's choices the row's α would change"
    )
    ax.set_title(f"α landscape on {summary['scenario']}, {len(summary['seeds'])} seeds")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out)
    plt.close(fig)
    return Path(out)


def _changed_label(t: dict) -> str:
    changed = t.get("choices_changed")
    return "" if changed is None else f"; {percent(changed)}"


def check_landscape_folder(out: str | Path, *, resume: bool, force: bool) -> None:
    """An output folder holding another landscape's runs is kept unless ``resume`` (go on with
    them) or ``force`` (delete them): never lose finished runs by accident."""
    log = Path(out) / "runs.jsonl"
    if not os.path.lexists(log) or resume:
        return
    if not force:
        n = sum(1 for line in _log_bytes(log).splitlines() if line.strip())
        if n == 0:
            return  # an empty log (a landscape stopped before its first run finished) holds nothing to keep
        raise OutputError(
            f"--out: holds a landscape's {n} finished runs ({log.name}); --resume goes on with them, --force replaces them",
            path=out,
        )
    for name in ("runs.jsonl", "landscape.json", "landscape.md", "landscape.png"):
        try:
            (Path(out) / name).unlink(missing_ok=True)
        except OSError as exc:
            raise OutputError(f"--force: cannot remove it ({exc.strerror})", path=Path(out) / name) from None


def _log_bytes(log: Path) -> bytes:
    """The bytes of a run log (none if it is missing); a folder, a device or a pipe is refused
    before reading (``read_input``: a device such as /dev/zero never ends)."""
    return read_input(log, OutputError) if log.exists() else b""


def read_runs(log: str | Path) -> tuple[dict[str, dict], int]:
    """The runs of a run log by key, and the byte offset where its whole lines end.

    A line that is not a run's record is ``OutputError`` naming the line: the log was damaged
    after it was written, and resuming over it would drop or repeat runs unseen. Only a last line
    with no newline that is not a record (a write cut by an interruption) is taken for a run not
    done: it is left out, the offset stops before it, and the next write replaces it."""
    log = Path(log)
    data = _log_bytes(log)
    done: dict[str, dict] = {}
    lines = data.split(b"\n")  # the last item: what follows the last newline (b"" when none)
    start = end = 0
    for number, line in enumerate(lines, start=1):
        cut = number == len(lines)  # no newline after it
        if line.strip():
            try:
                entry = _run_record(line)
            except ValueError as exc:
                if cut:
                    break  # a line cut by an interruption: that run is done again
                raise OutputError(
                    f"line {number}: {exc}; delete or mend that line to keep the other runs, "
                    "or use --force to replace them all",
                    path=log,
                ) from None
            done[entry["key"]] = entry
        start += len(line) + 1
        end = min(start, len(data))
    return done, end


def _run_record(line: bytes) -> dict:
    """A run log's line as a run's record, else ``ValueError`` saying what it is instead."""
    expected = "expected a run record with " + ", ".join(f"'{k}'" for k in RUN_FIELDS)
    try:
        entry = loads(line.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{expected}, got bytes that are not UTF-8 text (at byte {exc.start} of the line)") from None
    except ValueError:  # not JSON, or nested too deeply
        raise ValueError(f"{expected}, got a line that is not JSON") from None
    if not isinstance(entry, dict):
        raise ValueError(f"{expected}, got {shown(entry)}")
    missing = [k for k in RUN_FIELDS if k not in entry]
    if missing:
        raise ValueError(f"{expected}; '{missing[0]}' is missing")
    if not isinstance(entry["key"], str):
        raise ValueError(f"key 'key': expected a string, got {shown(entry['key'])}")
    for name in RUN_FIELDS[1:]:
        problem = figure_problem(entry[name])
        if problem:
            raise ValueError(f"key {name!r}: {problem}")
    return entry


def _open_log(path: Path):
    """The run log opened to append and read its end, unbuffered (a test replaces it)."""
    return open(path, "a+b", buffering=0)


class _RunLog:
    """Appends a run's record a line at a time; opened at the first record, so a landscape that
    fails before any run finishes (a scheduler it cannot reach) leaves no log behind. The
    file is cut back to ``end`` (the whole lines ``read_runs`` kept) before the first write, and a
    failed write is undone back to the last whole line."""

    def __init__(self, path: Path, end: int | None = None) -> None:
        self.path, self.end, self.file = path, end, None

    def append(self, record: dict, kept: int) -> None:
        line = (json.dumps(record) + "\n").encode("utf-8")
        start = None
        try:
            if self.file is None:
                self.file = _open_log(self.path)
                if self.end is not None and self.file.seek(0, os.SEEK_END) > self.end:
                    self.file.truncate(self.end)  # the cut last line that read_runs left out
            start = self.file.seek(0, os.SEEK_END)
            if start > 0:
                self.file.seek(start - 1)
                if self.file.read(1) != b"\n":
                    line = b"\n" + line  # a whole record with no newline after it: keep it whole
            view = memoryview(line)
            while view:
                written = self.file.write(view)
                if not written:
                    raise OSError(errno.EIO, "the file took no bytes")
                view = view[written:]
        except OSError as exc:
            if start is not None:
                with contextlib.suppress(OSError):  # else left as a cut last line, which read_runs passes over
                    self.file.truncate(start)
            raise OutputError(
                f"cannot write ({exc.strerror or exc}); the {kept} runs before are kept in it: "
                "go on with the same command and --resume",
                path=self.path,
            ) from None

    def close(self) -> None:
        if self.file is not None:
            self.file.close()
            self.file = None


def run_landscape(
    scenario: Scenario,
    rows: Sequence[Row],
    seeds: Sequence[int],
    out: str | Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    cycles: int | None = None,
    resume: bool = False,
    on_run: Callable[[dict, int, int], None] | None = None,
) -> dict:
    """Run every row on every seed (skipping what ``runs.jsonl`` already holds with ``resume``),
    then write ``landscape.json``, ``landscape.md`` and ``landscape.png``; returns the summary."""
    from rescue_des.experiments import run_tasks

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = _with_reference(rows)
    log = out / "runs.jsonl"
    done: dict[str, dict] = {}
    end = None
    if resume:
        done, end = read_runs(log)
    cells = [Cell(scenario, row, s, cycles) for row in rows for s in seeds]
    todo = [c for c in cells if c.key not in done]
    from rescue_des.errors import Interrupted

    writer = _RunLog(log, end)
    tasks = run_tasks(run_cell, todo, jobs=jobs, scheduler=scheduler)
    try:
        for n, (k, result) in enumerate(tasks, start=1):
            writer.append(result, kept=len(done))
            done[todo[k].key] = result
            if on_run:
                on_run(result, n, len(todo))
    except Interrupted as exc:
        finished = len(done)
        raise Interrupted(
            f"{exc}; {finished} of {len(cells)} runs are kept in {log}: go on with the same command and --resume",
            signum=exc.signum,
        ) from None
    finally:
        tasks.close()  # a failed write stops the work still running (a pool, a Dask client)
        writer.close()
    summary = _finite(summarize(rows, seeds, done, scenario, cycles))  # as written: no NaN (None instead)
    summary["cycles"] = cycles or scenario.run.cycles
    write_json_atomic(out / "landscape.json", summary)
    write_text_atomic(out / "landscape.md", markdown(summary))
    plot(summary, out / "landscape.png")
    return summary


def _with_reference(rows: Sequence[Row]) -> list[Row]:
    """The rows with the references first (uniform is what every row is compared with). Names
    are the rows' identity in the table and the run log, so two rows may not share one, and a
    row named like a reference must be that reference (else "uniform" would silently change)."""
    given: dict[str, Row] = {}
    for row in rows:
        if row.name in given:
            raise RescueDesError(f"row {row.name!r} is given twice: each row needs its own name")
        given[row.name] = row
    refs = {r.name: r for r in reference_rows()}
    for name, row in given.items():
        if name in refs and row != refs[name]:
            raise RescueDesError(f"row {name!r}: that is a reference row's name; give your row another name")
    return [r for name, r in refs.items() if name not in given] + list(rows)


def _finite(x):
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
