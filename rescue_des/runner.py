"""One run with its recordings: the model runs, the sinks watch (the model never imports them).

``run`` is the Python API (``from rescue_des import load_scenario, run``); the CLI's ``run``
command calls it too, so both return the same ``RunResult``.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from rescue_des.engine import Simulation
from rescue_des.errors import (
    RAISED,
    SIGTERM,
    STOPS,
    Interrupted,
    OutputError,
    Terminated,
    raise_interrupt,
    raise_terminated,
    signal_of,
)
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


#: seconds within which a second signal is taken as the first one again, not as "stop at once"
SAME_STOP_S = 1.0


@contextlib.contextmanager
def _stop_on_sigint(sim: Simulation, recordings: list[Path]) -> Iterator[list[int]]:
    """Ctrl-C stops the run at the end of its cycle (never in the middle of a write), so the
    recordings are closed whole; ``Interrupted`` says where. A second Ctrl-C stops at once
    (one within ``SAME_STOP_S`` of the first is the same request: a terminal's Ctrl-C reaches
    every process of the group, and a pool's parent passes it on to its workers too).
    Yields the signals taken, for what comes after the last cycle (closing the recordings).

    SIGTERM does the same where the process has a handler of its own for it (the command line's,
    a pool worker's); where it has the default one, SIGTERM ends the process as it always does."""
    asked: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield asked  # signals reach only the main thread (e.g. a Dask worker thread): nothing to do
        return
    if RAISED:  # a signal the command line raised, swallowed before it could end the command
        raise Interrupted("before the run started; nothing was recorded", signum=RAISED[0])
    previous: dict[int, object] = {}
    first: list[float] = []

    def on_signal(signum, frame) -> None:
        if asked:
            if time.monotonic() - first[0] < SAME_STOP_S:
                return
            raise Terminated if signum == SIGTERM else KeyboardInterrupt
        asked.append(signum)
        first.append(time.monotonic())
        before = previous.get(signum)
        if callable(before) and before not in (signal.default_int_handler, raise_interrupt, raise_terminated):
            before(signum, frame)  # a handler that only takes note (a pool worker's) hears of it too

    def tick(cycle: int, total: int) -> None:
        if asked:
            kept = ", ".join(str(p) for p in recordings)
            partial = f"recordings are partial: {kept}" if kept else "nothing was recorded"
            raise Interrupted(f"at cycle {cycle} of {total}; {partial}", signum=asked[0])
        if progress is not None:
            progress(cycle, total)

    progress = sim.progress
    sim.progress = tick
    taken = [signal.SIGINT]
    if hasattr(signal, "SIGTERM") and callable(signal.getsignal(signal.SIGTERM)):
        taken.append(signal.SIGTERM)
    for signum in taken:
        previous[signum] = signal.signal(signum, on_signal)
    try:
        yield asked
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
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
    except STOPS as exc:
        raise Interrupted("before the run started; nothing was recorded", signum=signal_of(exc)) from None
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
    meta = make_meta(sim.scenario_as_run(), sim.seed, sim.cycles)
    # a signal while the recordings open or close is taken at the next cycle's end, or once they are closed
    with _stop_on_sigint(sim, paths) as asked:
        try:
            multi.start(meta, sim.prepared, sim.humans.kind, police_humans)
            sim.bus.subscribe(multi)
            result = sim.run()
        except BaseException:
            # every sink closed as far as it can be; the first error is the one to tell (a full disk
            # that stopped one recording usually fails the other's end marker too)
            with contextlib.suppress(Exception):
                multi.close(False)
            raise
        multi.close(True)
    if asked:
        kept = ", ".join(str(p) for p in paths)
        raise Interrupted(f"after the last cycle; the recordings are complete: {kept}", signum=asked[0])
    result.recordings = {k: str(v) for k, v in (("rrd", rerun), ("mcap", mcap)) if v is not None}
    return result
