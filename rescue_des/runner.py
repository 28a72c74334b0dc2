"""One run with its recordings: the model runs, the sinks watch (the model never imports them).

``run`` is the Python API (``from rescue_des import load_scenario, run``); the CLI's ``run``
command calls it too, so both return the same ``RunResult``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rescue_des.engine import Simulation
from rescue_des.result import RunResult
from rescue_des.scenario import Scenario
from rescue_des.world import POLICE_FORCE


def default_recording_paths(scenario: Scenario, seed: int, directory: str | Path | None = None) -> tuple[Path, Path]:
    """``recordings/<scenario>-<seed>.rrd`` and ``.mcap`` (the scenario's recording directory)."""
    folder = Path(directory if directory is not None else scenario.recording.directory)
    stem = f"{scenario.name}-{seed}"
    return folder / f"{stem}.rrd", folder / f"{stem}.mcap"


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
    sim = Simulation(scenario, seed=seed, **kwargs)
    sinks = []
    if rerun is not None:
        from rescue_des.record.rerun_sink import RerunSink

        sinks.append(RerunSink(rerun))
    if mcap is not None:
        from rescue_des.record.mcap_sink import McapSink

        sinks.append(McapSink(mcap))
    if not sinks:
        return sim.run()
    from rescue_des.record.sink import MultiSink, make_meta

    multi = MultiSink(sinks)
    police_humans = np.flatnonzero(sim.humans.kind == POLICE_FORCE)
    multi.start(make_meta(scenario, sim.seed, sim.cycles), sim.prepared, sim.humans.kind, police_humans)
    sim.bus.subscribe(multi)
    complete = False
    try:
        result = sim.run()
        complete = True
    finally:
        multi.close(complete)
    result.recordings = {k: str(v) for k, v in (("rrd", rerun), ("mcap", mcap)) if v is not None}
    return result
