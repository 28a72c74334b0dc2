"""One run with its recordings: the model runs, the sinks watch (the model never imports them).

``run`` is the Python API (``from rescue_des import load_scenario, run``); the CLI's ``run``
command calls it too, so both return the same ``RunResult``.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from rescue_des.engine import Simulation
from rescue_des.errors import Interrupted, OutputError
from rescue_des.result import RunResult
from rescue_des.scenario import Scenario
from rescue_des.world import POLICE_FORCE


def default_recording_paths(
    scenario: Scenario,
    seed: int,
    directory: str | Path | None = None,
    police: str | None = None,
    responders: str = "all",
) -> tuple[Path, Path]:
    """``recordings/<scenario>-<seed>-<police>.rrd`` and ``.mcap`` (``-nobody`` when nobody responds):
    runs that differ in their police or responders do not overwrite each other's recordings."""
    folder = Path(directory if directory is not None else scenario.recording.directory)
    who = "nobody" if responders == "none" else (police or scenario.police.coefficients)
    stem = f"{scenario.name}-{seed}-{who}"
    return folder / f"{stem}.rrd", folder / f"{stem}.mcap"


@contextlib.contextmanager
def _stop_on_sigint(sim: Simulation, recordings: list[Path]) -> Iterator[None]:
    """Ctrl-C stops the run at the end of its cycle (never in the middle of a write), so the
    recordings are closed whole; ``Interrupted`` says where. A second Ctrl-C stops at once."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signals reach only the main thread (e.g. a Dask worker thread): nothing to do
        return
    asked = []

    def on_sigint(signum, frame) -> None:
        if asked:
            raise KeyboardInterrupt
        asked.append(signum)
        if callable(previous) and previous is not signal.default_int_handler:
            previous(signum, frame)  # a handler that only takes note (a pool worker's) hears of it too

    def tick(cycle: int, total: int) -> None:
        if asked:
            kept = ", ".join(str(p) for p in recordings)
            partial = f"recordings are partial: {kept}" if kept else "nothing was recorded"
            raise Interrupted(f"at cycle {cycle} of {total}; {partial}")
        if progress is not None:
            progress(cycle, total)

    progress = sim.progress
    sim.progress = tick
    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        sim.progress = progress


def run(
    scenario: Scenario,
    seed: int | None = None,
    *,
    rerun: str | Path | None = None,
    mcap: str | Path | None = None,
    **kwargs,
) -> RunResult:
    """Run one simulation; write a Rerun and/or MCAP recording when given a path.

    Keyword arguments go to ``engine.Simulation`` (cycles, responders, police, coefficients,
    progress, prepared).
    """
    from rescue_des.atomic import check_output_file

    for path, option, suffix in ((rerun, "rerun=", ".rrd"), (mcap, "mcap=", ".mcap")):
        if path is not None:
            check_output_file(path, option, suffix)
    if rerun is not None and mcap is not None and Path(rerun).resolve() == Path(mcap).resolve():
        raise OutputError("rerun= and mcap= name the same file", path=rerun)
    try:
        sim = Simulation(scenario, seed=seed, **kwargs)
    except KeyboardInterrupt:
        raise Interrupted("before the run started; nothing was recorded") from None
    sinks = []
    if rerun is not None:
        from rescue_des.record.rerun_sink import RerunSink

        sinks.append(RerunSink(rerun))
    if mcap is not None:
        from rescue_des.record.mcap_sink import McapSink

        sinks.append(McapSink(mcap))
    paths = [Path(p) for p in (rerun, mcap) if p is not None]
    if not sinks:
        with _stop_on_sigint(sim, paths):
            return sim.run()
    from rescue_des.record.sink import MultiSink, make_meta

    multi = MultiSink(sinks)
    police_humans = np.flatnonzero(sim.humans.kind == POLICE_FORCE)
    multi.start(make_meta(sim.scenario_as_run(), sim.seed, sim.cycles), sim.prepared, sim.humans.kind, police_humans)
    sim.bus.subscribe(multi)
    complete = False
    try:
        with _stop_on_sigint(sim, paths):
            result = sim.run()
        complete = True
    finally:
        multi.close(complete)
    result.recordings = {k: str(v) for k, v in (("rrd", rerun), ("mcap", mcap)) if v is not None}
    return result
