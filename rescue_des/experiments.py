"""Learning chains and the papers' experiments, on one process, a process pool, or Dask.

A *chain* is N runs of one scenario and one police method, run k with a seed derived from
the scenario's seed and k; a learning method starts each run from the coefficients the
previous run ended with (the papers' protocol), a fixed one simply repeats. Chains are
independent of each other and deterministic, so they can run anywhere and give identical
results: serially, in a ``ProcessPoolExecutor`` (``jobs``), or on a Dask cluster
(``scheduler``: an address, or "local" for a ``LocalCluster``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rescue_des.atomic import write_json_atomic
from rescue_des.errors import STOPS, Interrupted, OutputError, RecordingError, UsageError, signal_of
from rescue_des.json_input import figure_problem, is_figure, loads, shown
from rescue_des.police.features import N_FEATURES
from rescue_des.police.registry import learns
from rescue_des.scenario import Scenario
from rescue_des.seeding import chain_seed

# what resuming a chain reads of each of its rows (the table, the plots, the next run's store)
ROW_COUNTS = ("civilians_alive", "burnt_buildings", "decisions", "coefficient_updates")


@dataclass(frozen=True)
class ChainSpec:
    """One chain: what to run, how many times, and where its files go."""

    scenario: Scenario
    method: str  # uniform | expert | belbic | prl | a plug-in learner's spec (police/registry.py)
    runs: int
    out_dir: str
    gamma: float | None = None  # PRL learning rate (None: the scenario's)
    label: str = ""
    record: str = "last"  # last | all | none
    resume: bool = False
    cycles: int | None = None
    force: bool = False  # replace a chain of other settings found in out_dir

    @property
    def name(self) -> str:
        return self.label or (f"{self.method} γ={self.gamma:g}" if self.gamma is not None else self.method)

    def effective_scenario(self) -> Scenario:
        if self.gamma is None:
            return self.scenario
        return self.scenario.with_changes(**{"police.gamma": float(self.gamma)})

    def settings(self) -> dict:
        """What makes two chains the same chain: a resumed chain must match it, key by key."""
        scenario = self.effective_scenario()
        return {
            "method": self.method,
            "scenario": scenario.name,
            "gamma": scenario.police.gamma,
            "cycles": self.cycles or scenario.run.cycles,
            "seed": scenario.run.seed,
            "scenario_sha256": scenario.content_sha256(),
        }


@dataclass
class ChainResult:
    spec_name: str
    scenario: str
    method: str
    rows: list[dict] = field(default_factory=list)

    @property
    def scores(self) -> list[float]:
        return [r["score"] for r in self.rows]


def _row(k: int, seed: int, result) -> dict:
    alpha = None
    if result.coefficients:
        per_police = [p["alpha"] for p in result.coefficients["police"].values()]
        alpha = np.mean(np.asarray(per_police, dtype=float), axis=0).round(6).tolist()
    return {
        "run": k,
        "seed": seed,
        "score": result.score,
        "score_rsl21": result.score_rsl21,
        "civilians_alive": result.civilians_alive,
        "humans_alive": result.humans_alive,
        "burnt_buildings": result.burnt_buildings,
        "blocked_roads_end": result.blocked_roads_end,
        "decisions": result.decisions,
        "coefficient_updates": result.coefficient_updates,
        "alpha_mean": alpha,
        "digest": result.digest,
        "wall_s": result.wall_s,
    }


def _coefficient_file(out: Path, k: int) -> Path:
    return out / "coefficients" / f"run-{k:03d}.json"


def _chain_files(out: Path) -> list[Path]:
    """What a chain leaves in its folder (and what ``--force`` removes)."""
    files = [out / "results.json", *sorted(out.glob("coefficients/run-*.json"))]
    return files + sorted(out.glob("recordings/run-*.rrd")) + sorted(out.glob("recordings/run-*.mcap"))


def _remove_unfinished(out: Path, finished: int) -> None:
    """The files an interrupted attempt left of the runs after the last finished one: run again
    without recording, run k would otherwise list as finished beside its old partial recording."""
    left = [*_chain_files(out)[1:], *out.glob("recordings/run-*.rrd.compact")]
    for path in left:
        number = path.name.split(".")[0].removeprefix("run-")
        if number.isdigit() and int(number) > finished:
            path.unlink(missing_ok=True)


_AGAIN = "; mend that key, or use --force to replace the chain"


def _read_results(path: Path) -> dict:
    """A chain's results, checked as far as resuming reads them: one line naming the key otherwise."""
    try:
        done = loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:  # ValueError: not UTF-8, not JSON, nested too deeply
        raise OutputError(f"cannot read this chain's results ({exc}); use --force to replace it", path=path) from None
    if not isinstance(done, dict) or not isinstance(done.get("rows"), list):
        raise OutputError("not a chain's results (no 'rows'); use --force to replace it", path=path)
    if "settings" in done and not isinstance(done["settings"], dict):
        raise OutputError(
            f"key 'settings': expected an object of the chain's settings, got {shown(done['settings'])}{_AGAIN}",
            path=path,
        )
    expected = "a run's row with 'run', 'seed', 'score', " + ", ".join(f"'{k}'" for k in ROW_COUNTS)
    for k, row in enumerate(done["rows"]):
        key = f"rows[{k}]"
        if not isinstance(row, dict):
            raise OutputError(f"key {key!r}: expected {expected}, got {shown(row)}{_AGAIN}", path=path)
        missing = [name for name in ("run", "seed", "score", *ROW_COUNTS) if name not in row]
        if missing:
            raise OutputError(f"key {key!r}: expected {expected}; '{missing[0]}' is missing{_AGAIN}", path=path)
        if not isinstance(row["run"], int) or isinstance(row["run"], bool) or row["run"] != k + 1:
            raise OutputError(
                f"key '{key}.run': expected {k + 1} (rows are runs 1, 2, ... in order), got {shown(row['run'])}{_AGAIN}",
                path=path,
            )
        for name in ("seed", "score", *ROW_COUNTS):
            problem = figure_problem(row[name], whole=name != "score")
            if problem:
                raise OutputError(f"key '{key}.{name}': {problem}{_AGAIN}", path=path)
        alpha = row.get("alpha_mean")
        if alpha is not None and not (
            isinstance(alpha, list) and len(alpha) == N_FEATURES and all(is_figure(a) for a in alpha)
        ):
            raise OutputError(
                f"key '{key}.alpha_mean': expected null or a list of {N_FEATURES} finite numbers, "
                f"got {shown(alpha)}{_AGAIN}",
                path=path,
            )
    return done


def check_chain_folder(spec: ChainSpec) -> dict | None:
    """The results already in ``spec.out_dir`` that the chain will continue (``resume``), or None.

    A folder holding another chain is refused, saying what is there: on resume, a chain of other
    settings (a mixed chain would carry the new label); without it, any chain, unless ``force``
    (which removes the old chain's files, so no stale ``coefficients/run-NNN.json`` stays).
    """
    out = Path(spec.out_dir)
    results_path = out / "results.json"
    if not results_path.exists():
        if not spec.resume and spec.force:
            for stale in _chain_files(out):
                stale.unlink(missing_ok=True)
        return None
    if spec.force and not spec.resume:
        for stale in _chain_files(out):
            stale.unlink(missing_ok=True)
        return None
    done = _read_results(results_path)
    settings = done.get("settings") or {"method": done.get("method"), "scenario": done.get("scenario")}
    what = f"a chain of {len(done['rows'])} runs ({settings.get('method')!r} on {settings.get('scenario')!r})"
    if not spec.resume:
        raise OutputError(
            f"already holds {what}; continue it with --resume, or replace it with --force", path=results_path
        )
    mine = spec.settings()
    for key in mine:
        if key in settings and settings[key] != mine[key]:
            raise OutputError(
                f"key {key!r}: holds {what} with {key} = {settings[key]!r}, not {mine[key]!r}; "
                "resume with the chain's own settings, or use another --out",
                path=results_path,
            )
    return done


def _chain_run(spec: ChainSpec, chain: ChainResult, k: int, coefficients, on_row) -> dict | None:
    """Run k of a chain, its store and its row saved (store first: a row is kept only with its store);
    returns the coefficients run k + 1 starts from."""
    from rescue_des.police.coefficients import save_coefficients
    from rescue_des.runner import run

    out = Path(spec.out_dir)
    scenario = spec.effective_scenario()
    seed = chain_seed(scenario.run.seed, k)
    record = spec.record == "all" or (spec.record == "last" and k == spec.runs)
    stem = out / "recordings" / f"run-{k:03d}"
    result = run(
        scenario,
        seed=seed,
        cycles=spec.cycles,
        police=spec.method,
        coefficients=coefficients if learns(spec.method) else None,
        rerun=stem.with_suffix(".rrd") if record else None,
        mcap=stem.with_suffix(".mcap") if record else None,
    )
    row = _row(k, seed, result)
    if result.coefficients is not None:
        save_coefficients(
            _coefficient_file(out, k), result.coefficients, run={"run": k, "seed": seed, "score": result.score}
        )
        coefficients = result.coefficients
    chain.rows.append(row)
    write_json_atomic(
        out / "results.json",
        {
            "scenario": scenario.name,
            "method": spec.method,
            "label": spec.name,
            "settings": spec.settings(),
            "rows": chain.rows,
        },
    )
    if on_row:
        on_row(row)
    return coefficients


def run_chain(spec: ChainSpec, on_row: Callable[[dict], None] | None = None) -> ChainResult:
    """Run (or resume) one chain; writes ``results.json`` and the coefficients after every run.

    Ctrl-C during a run raises ``Interrupted`` naming the run and how to go on (``--resume``)."""
    from rescue_des.police.coefficients import load_coefficients

    out = Path(spec.out_dir)
    scenario = spec.effective_scenario()
    chain = ChainResult(spec.name, scenario.name, spec.method)
    coefficients = None
    done = check_chain_folder(spec)
    if done is not None:
        chain.rows = [r for r in done["rows"] if _coefficient_file(out, r["run"]).exists() or not learns(spec.method)]
        if chain.rows and learns(spec.method):
            coefficients = load_coefficients(_coefficient_file(out, chain.rows[-1]["run"]))
        for row in chain.rows:
            if on_row:
                on_row({**row, "resumed": True})
    _remove_unfinished(out, len(chain.rows))
    for k in range(len(chain.rows) + 1, spec.runs + 1):
        try:
            coefficients = _chain_run(spec, chain, k, coefficients, on_row)
        except (Interrupted, *STOPS) as exc:
            where = str(exc) if isinstance(exc, Interrupted) else "between two runs"
            raise Interrupted(
                f"{where} (run {k} of {spec.runs}); {_kept(out, k)}; go on with the same command and --resume",
                signum=signal_of(exc),
            ) from None
        except (OutputError, RecordingError) as exc:  # a write that failed: a full disk, say
            raise type(exc)(
                f"{exc} (run {k} of {spec.runs}); {_kept(out, k)}; once it can be written, go on with --resume"
            ) from None
    return chain


def _kept(out: Path, k: int) -> str:
    """What a chain stopped in run k has kept."""
    return {1: f"no run of {out} was finished", 2: f"run 1 is saved in {out}"}.get(
        k, f"runs 1-{k - 1} are saved in {out}"
    )


_STOP_ASKED: list[int] = []  # in a pool worker: Ctrl-C or SIGTERM was seen (between runs, or during one)
#: seconds a pool worker told SIGTERM lives on: time to end its run and be told to stop by the
#: pool; a worker nobody tells (the pool's own SIGTERM to the rest when one of them died) then ends
WORKER_SIGTERM_GRACE_S = 60


def _note_sigint(signum, frame) -> None:
    _STOP_ASKED.append(signum)


def _note_sigterm(signum, frame) -> None:
    import signal

    _STOP_ASKED.append(signum)
    signal.alarm(WORKER_SIGTERM_GRACE_S)  # SIGALRM's default action ends the process


def _worker_init() -> None:
    """A pool worker notes Ctrl-C and SIGTERM instead of dying at once; during a run the runner's
    own handler stops that run at the end of a cycle (and notes it here too), so its recordings
    are closed whole, as the command line does for a run of its own."""
    import signal

    from rescue_des.errors import RAISED

    RAISED.clear()  # what the parent had raised is the parent's
    signal.signal(signal.SIGINT, _note_sigint)
    if hasattr(signal, "SIGALRM"):
        signal.signal(signal.SIGTERM, _note_sigterm)


def execute(specs: Sequence[ChainSpec], jobs: int = 1, scheduler: str | None = None) -> list[ChainResult]:
    """Run independent chains; results come back in the order of ``specs`` whatever the executor."""
    out: list = [None] * len(specs)
    for k, result in run_tasks(run_chain, list(specs), jobs=jobs, scheduler=scheduler):
        out[k] = result
    return out


def _in_worker(fn: Callable, item):
    """``fn(item)`` in a pool worker, unless Ctrl-C came first: work already queued does not start."""
    if _STOP_ASKED:
        raise Interrupted(f"before {getattr(item, 'out_dir', 'a queued task')} started", signum=_STOP_ASKED[0])
    return fn(item)


def connect(scheduler: str):
    """A Dask ``Client`` of the scheduler at ``scheduler``, or ``UsageError`` with one line: an
    address Dask cannot read, or no scheduler there (within Dask's connect timeout,
    ``distributed.comm.timeouts.connect``, 30 s unless configured)."""
    from dask.distributed import Client

    try:
        return Client(scheduler)
    except (OSError, ValueError, TypeError) as exc:  # OSError: TimeoutError, refused, unknown host
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise UsageError(f"--scheduler {scheduler}: cannot connect ({reason})") from None


def run_tasks(
    fn: Callable, items: Sequence, jobs: int = 1, scheduler: str | None = None
) -> Iterator[tuple[int, object]]:
    """``fn(item)`` for every item, serially, on ``jobs`` processes, or on Dask (an address, or
    "local" for a ``LocalCluster``); yields ``(index, result)`` as each finishes, so a caller can
    keep what is done before an interruption. Ctrl-C in a process pool is passed on to the workers
    (each closes its recordings) and becomes ``Interrupted``, naming ``--resume``."""
    items = list(items)
    if scheduler is not None:
        from dask.distributed import Client, LocalCluster, as_completed

        def on(client):
            futures = client.map(fn, items, pure=False)
            index = {f.key: k for k, f in enumerate(futures)}
            for future in as_completed(futures):
                yield index[future.key], future.result()

        if scheduler == "local":
            with (
                LocalCluster(
                    n_workers=max(jobs, 1), threads_per_worker=1, processes=True, dashboard_address=None
                ) as cl,
                Client(cl) as client,
            ):
                yield from on(client)
            return
        with connect(scheduler) as client:
            yield from on(client)
        return
    if jobs <= 1 or len(items) <= 1:
        for k, item in enumerate(items):
            yield k, fn(item)
        return
    import functools
    import os
    import signal
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # never more workers than tasks: a fork-started pool starts all of them at once
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(items)), initializer=_worker_init)
    task = functools.partial(_in_worker, fn)
    try:
        futures = {pool.submit(task, item): k for k, item in enumerate(items)}
        for future in as_completed(futures):
            yield futures[future], future.result()
    except STOPS as exc:
        # only this process was told (kill -INT, kill -TERM): tell the workers, so that each closes its recordings
        workers = list((pool._processes or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for worker in workers:
            if worker.is_alive() and worker.pid is not None:
                os.kill(worker.pid, signal.SIGINT)
        for worker in workers:
            worker.join(timeout=30)
        raise Interrupted(
            "while work ran in parallel; what finished is saved; go on with the same command and --resume",
            signum=signal_of(exc),
        ) from None
    finally:  # an interrupted caller does not wait for the tasks nobody will read
        pool.shutdown(wait=True, cancel_futures=True)


def welch(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """Welch's t-test of a against b: (t, two-sided p); NaN when either side has no spread."""
    from scipy.stats import ttest_ind

    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2 or (a.std() == 0 and b.std() == 0):
        return float("nan"), float("nan")
    res = ttest_ind(a, b, equal_var=False)
    return float(res.statistic), float(res.pvalue)


def paired(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """Mean of a − b over runs with the same seeds, and the paired t-test's two-sided p
    (the chains share their seeds, so each run is a matched pair)."""
    from scipy.stats import ttest_rel

    a, b = np.asarray(a, float), np.asarray(b, float)
    d = a - b
    if len(d) < 2 or d.std() == 0:
        return float(d.mean()) if len(d) else float("nan"), float("nan")
    return float(d.mean()), float(ttest_rel(a, b).pvalue)
