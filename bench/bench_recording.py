"""What recording costs: a 300-cycle default run without recording, with MCAP, with Rerun, with both.

All sides run in this one process, alternating, best of ``--repeat``; prints wall times, the
ratio to the unrecorded run, and the file sizes. Target (README): both recordings ≤ 1.5×.

    python bench/bench_recording.py [--repeat 3] [--cycles 300]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rescue_des import load_scenario, run
from rescue_des.city.load import load_city
from rescue_des.city.prepared import prepare_city


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cycles", type=int, default=300)
    args = ap.parse_args()
    scen = load_scenario(None)
    prepared = prepare_city(load_city(scen), scen.police.free_police, seed=scen.map.generate.seed)
    sides = {"none": (False, False), "mcap": (False, True), "rerun": (True, False), "both": (True, True)}
    best: dict[str, float] = {}
    sizes: dict[str, tuple[int, int]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            for name, (rrd, mcap) in sides.items():
                paths = (Path(tmp, f"{name}.rrd") if rrd else None, Path(tmp, f"{name}.mcap") if mcap else None)
                t = time.perf_counter()
                run(scen, seed=1, cycles=args.cycles, prepared=prepared, rerun=paths[0], mcap=paths[1])
                wall = time.perf_counter() - t
                best[name] = min(best.get(name, wall), wall)
                sizes[name] = tuple(p.stat().st_size if p else 0 for p in paths)
    base = best["none"]
    print(f"{'recording':>9} {'wall s':>7} {'ratio':>6} {'rrd MB':>7} {'mcap MB':>8}")
    for name in sides:
        rrd, mcap = sizes[name]
        print(f"{name:>9} {best[name]:>7.2f} {best[name] / base:>6.2f} {rrd / 1e6:>7.2f} {mcap / 1e6:>8.2f}")


if __name__ == "__main__":
    main()
