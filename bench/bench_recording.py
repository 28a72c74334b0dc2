"""What recording costs: a 300-cycle default run without recording, with MCAP, with Rerun, with both.

All sides run in this one process, interleaved (the order rotates each repeat), best of
``--repeat``; prints wall and CPU seconds (CPU counts every thread: Rerun encodes and writes on
its own), each as a ratio to the unrecorded run, the file sizes and the `.rrd`'s chunk count.
On a shared machine the wall ratio swings with the neighbours' load; the CPU ratio much less.
Target: both recordings ≤ 1.3×.

    python bench/bench_recording.py [--repeat 5] [--cycles 300]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rerun.chunk import RrdReader

from rescue_des import load_scenario, run
from rescue_des.city.load import load_city
from rescue_des.city.prepared import prepare_city

SIDES = {"none": (False, False), "MCAP": (False, True), "Rerun": (True, False), "both": (True, True)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cycles", type=int, default=300)
    args = ap.parse_args()
    scen = load_scenario(None)
    prepared = prepare_city(load_city(scen), scen.police.free_police, seed=scen.map.generate.seed)
    names = list(SIDES)
    wall: dict[str, float] = {}
    cpu: dict[str, float] = {}
    sizes: dict[str, tuple[int, int]] = {}
    chunks: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        run(scen, seed=1, cycles=10, prepared=prepared, rerun=Path(tmp, "warm.rrd"), mcap=Path(tmp, "warm.mcap"))
        for r in range(args.repeat):
            for name in names[r % len(names) :] + names[: r % len(names)]:
                rrd, mcap = SIDES[name]
                paths = (Path(tmp, f"{name}.rrd") if rrd else None, Path(tmp, f"{name}.mcap") if mcap else None)
                w, c = time.perf_counter(), time.process_time()
                run(scen, seed=1, cycles=args.cycles, prepared=prepared, rerun=paths[0], mcap=paths[1])
                w, c = time.perf_counter() - w, time.process_time() - c
                wall[name], cpu[name] = min(wall.get(name, w), w), min(cpu.get(name, c), c)
                sizes[name] = tuple(p.stat().st_size if p else 0 for p in paths)
                if paths[0] is not None:
                    chunks[name] = sum(1 for _ in RrdReader(paths[0]).stream())
    print(f"{args.cycles} cycles, default city, every responder; best of {args.repeat}\n")
    print("| recording | wall s | wall ratio | CPU s | CPU ratio | `.rrd` MB | `.rrd` chunks | `.mcap` MB |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in names:
        rrd, mcap = sizes[name]
        print(
            f"| {name} | {wall[name]:.2f} | {wall[name] / wall['none']:.2f} | {cpu[name]:.2f} | "
            f"{cpu[name] / cpu['none']:.2f} | {f'{rrd / 1e6:.2f}' if rrd else ''} | {chunks.get(name, '')} | "
            f"{f'{mcap / 1e6:.2f}' if mcap else ''} |"
        )


if __name__ == "__main__":
    main()
