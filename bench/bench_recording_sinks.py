"""Benchmark the recording sinks: a synthetic 300-cycle stream through Rerun and MCAP.

The city is the generated default (``city.generate``, ~1,300 buildings, ~600 roads) with 30
agents (10 fire brigades, 10 police, 10 ambulance teams) and 70 civilians; the events come from
``tests/synthetic.py``. Each sink gets the same, pre-built stream, so the times are the sinks'
own. Prints one row per sink: events, wall seconds, events per second, file size.

    .venv/bin/python bench/bench_recording_sinks.py [--cycles 300] [--out DIR] [--keep]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rescue_des.city.generate import CityParams, generate_city
from rescue_des.city.prepared import prepare_city
from rescue_des.record.mcap_sink import McapSink
from rescue_des.record.rerun_sink import RerunSink
from rescue_des.world import CIVILIAN, POLICE_FORCE

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the checkout's root: its tests/
from tests.synthetic import human_kinds, synthetic_events, synthetic_meta


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="directory for the files (default: a temporary one)")
    args = parser.parse_args()

    t0 = time.perf_counter()
    city = generate_city(CityParams(fire_brigades=10, police_forces=10, ambulance_teams=10), seed=2006)
    prepared = prepare_city(city, free_police=2, seed=2006)
    kind = human_kinds(prepared)
    police = np.flatnonzero(kind == POLICE_FORCE)
    events = list(synthetic_events(prepared, cycles=args.cycles, seed=args.seed))
    meta = synthetic_meta("bench", args.seed, args.cycles)
    agents = int(np.count_nonzero(kind != CIVILIAN))
    print(
        f"city: {city.n_buildings} buildings, {city.n_roads} roads, {prepared.paths.n_paths} paths, "
        f"{agents} agents + {len(kind) - agents} civilians; {args.cycles} cycles, {len(events)} events "
        f"(built in {time.perf_counter() - t0:.2f} s)"
    )

    tmp = None
    if args.out is None:
        tmp = tempfile.TemporaryDirectory()
        out = Path(tmp.name)
    else:
        out = args.out
        out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, make, file in (
        ("rerun", RerunSink, out / "bench.rrd"),
        ("mcap", McapSink, out / "bench.mcap"),
    ):
        sink = make(file)
        start = time.perf_counter()
        sink.start(meta, prepared, kind, police)
        for e in events:
            sink(e)
        sink.close(True)
        wall = time.perf_counter() - start
        rows.append(
            (name, len(events), wall, len(events) / wall, file.stat().st_size, file if tmp is None else file.name)
        )

    print(f"\n| {'sink':<6} | {'events':>7} | {'wall s':>7} | {'events/s':>9} | {'file MB':>8} | file")
    print(f"|{'-' * 8}|{'-' * 9}|{'-' * 9}|{'-' * 11}|{'-' * 10}|-----")
    for name, n, wall, rate, size, file in rows:
        print(f"| {name:<6} | {n:>7} | {wall:>7.3f} | {rate:>9.0f} | {size / 1e6:>8.2f} | {file}")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
