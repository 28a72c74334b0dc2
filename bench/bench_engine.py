"""Engine speed: cycles per second without recording, per city size, and the memory peak.

Each case runs in its own process (so the peak RSS is that run's). Prints a table; targets
(README): a 300-cycle default run with nobody responding under 1 s, with every responder under
2 s, cost growing about linearly with the number of buildings.

    python bench/bench_engine.py [--cycles 300] [--kobe ../shared/maps/kobe-legacy] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

CASE = r"""
import json, resource, sys, time
from rescue_des import load_scenario, run
from rescue_des.city.load import load_city
from rescue_des.city.prepared import prepare_city
from rescue_des.scenario import parse_scenario
spec = json.loads(sys.argv[1])
if spec["map"] == "kobe":
    scen = parse_scenario({"name": "kobe", "map": {"format": "legacy", "path": spec["kobe"]}})
elif spec["map"] == "default":
    scen = load_scenario(None)
else:
    scen = parse_scenario({"name": f"gen{spec['map']}", "map": {"format": "generated", "generate": {"buildings": spec["map"]}},
                           "population": {"civilians": spec["map"] // 18, "fire_brigades": 10, "police_forces": 10,
                                          "ambulance_teams": 8, "fire_points": max(5, spec["map"] // 260)}})
t0 = time.perf_counter()
prepared = prepare_city(load_city(scen), scen.police.free_police, seed=scen.map.generate.seed)
setup = time.perf_counter() - t0
best = None
for _ in range(spec["repeat"]):
    t = time.perf_counter()
    r = run(scen, seed=1, cycles=spec["cycles"], responders=spec["responders"], prepared=prepared)
    wall = time.perf_counter() - t
    best = wall if best is None else min(best, wall)
print(json.dumps({"buildings": prepared.city.n_buildings, "roads": prepared.city.n_roads, "setup_s": setup,
                  "run_s": best, "decisions": r.decisions, "messages": r.messages, "events": r.events,
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycles", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--kobe", default=str(Path(__file__).resolve().parents[2] / "shared" / "maps" / "kobe-legacy"))
    args = ap.parse_args()
    cases = [("default", "none"), ("default", "all")]
    if Path(args.kobe, "node.bin").exists():
        cases += [("kobe", "none"), ("kobe", "all")]
    cases += [(1000, "none"), (5000, "none"), (20000, "none"), (5000, "all")]
    print(
        f"{'city':>8} {'resp':>5} {'buildings':>9} {'roads':>6} {'setup s':>8} {'run s':>7} {'cycles/s':>9} "
        f"{'µs/cyc/bldg':>11} {'decisions/s':>11} {'messages/s':>10} {'peak MB':>8}"
    )
    for city, responders in cases:
        spec = {"map": city, "responders": responders, "cycles": args.cycles, "repeat": args.repeat, "kobe": args.kobe}
        out = subprocess.run([sys.executable, "-c", CASE, json.dumps(spec)], capture_output=True, text=True, check=True)
        m = json.loads(out.stdout.strip().splitlines()[-1])
        per_cycle = m["run_s"] / args.cycles
        print(
            f"{city!s:>8} {responders:>5} {m['buildings']:>9} {m['roads']:>6} {m['setup_s']:>8.2f} {m['run_s']:>7.2f} "
            f"{1 / per_cycle:>9.0f} {1e6 * per_cycle / m['buildings']:>11.2f} {m['decisions'] / m['run_s']:>11.0f} "
            f"{m['messages'] / m['run_s']:>10.0f} {m['peak_mb']:>8.0f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
