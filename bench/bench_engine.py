"""Engine speed: run time and memory peak per city size, without recording, and the speed ratios.

Each case runs in its own process, so its peak RSS (``ru_maxrss``) is that run's alone, city
generation included. The ratios are of times measured in this one run (the machine's load
changes between runs, so only ratios taken together compare). Targets:

- default city, every responder ÷ nobody responding ≤ 4;
- 20,000 buildings with ~1,100 humans ÷ default city with every responder ≤ 6, under 1 GB;
- ``--big``: a 50,000-building city with ~3,000 humans completes 300 cycles (time, memory).

Times are the best of ``--repeat`` runs (two for the 20,000-building city, one for the
50,000), wall clock and CPU (the CPU time suffers less from a busy machine), all on one
prepared city, so every case is measured alike: the first run on a prepared city also builds
the tables it keeps for the next (fire view factors, sight, refuge distances; ``first s``). The cost-growth line gives the time per human-cycle of every run with responders: flat means
the agents' cost grows with their number only, not with the map.

``--rounds N`` runs the whole list of cases N times over, in turn, and each case keeps its best
round (least CPU time; its peak is the largest of its rounds): a shared machine's speed drifts
by a fifth from one hour to the next, and interleaved rounds spread that drift over every case
alike, so the ratios move less than with more repeats of each case in a row.

Kobe (``--kobe``) and the papers' Virtual City (``scenarios/vc2006.toml``, where the map search
path finds ``vc-legacy``) run with and without responders when their maps are there.

    python bench/bench_engine.py [--cycles 300] [--repeat 3] [--rounds 1] [--big] [--physics] [--kobe DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import NoReturn

from rescue_des.city.mapsearch import find_map_folder

CASE = r"""
import json, resource, sys, time
from rescue_des import load_scenario, run
from rescue_des.city.load import load_city
from rescue_des.city.prepared import prepare_city
from rescue_des.scenario import parse_scenario
spec = json.loads(sys.argv[1])
if spec.get("inert"):  # a probe (bench/agent_shares.py): these kinds keep their place but never act
    import importlib
    def sleep_forever(self):
        yield self.sim.env.event()
    for module, name in spec["inert"]:
        getattr(importlib.import_module(module), name).run = sleep_forever
if spec["map"] == "kobe":
    scen = parse_scenario({"name": "kobe", "map": {"format": "legacy", "path": spec["kobe"]}})
elif spec["map"] == "vc2006":
    scen = load_scenario(spec["vc2006"])
elif spec["map"] == "default":
    scen = load_scenario(None)
else:
    n = spec["map"]
    scen = parse_scenario({"name": f"gen{n}", "map": {"format": "generated", "generate": {"buildings": n}},
                           "population": {"civilians": spec.get("civilians") or n // 18, "fire_brigades": 10,
                                          "police_forces": 10, "ambulance_teams": 8, "fire_points": max(5, n // 260)}})
t0 = time.perf_counter()
prepared = prepare_city(load_city(scen), scen.police.free_police, seed=scen.map.generate.seed)
setup = time.perf_counter() - t0
if spec.get("free_routing"):  # a probe (bench/agent_shares.py): the same run, its routes read off a tape
    from rescue_des.city.routing import RouteTrees
    searched, tape = RouteTrees.route, []
    def taping(self, *question):
        route = searched(self, *question)
        tape.append(route)
        return None if route is None else list(route)
    RouteTrees.route = taping
    taped = run(scen, seed=1, cycles=spec["cycles"], responders=spec["responders"], prepared=prepared).digest
    def replaying(self, *question):
        route = next(answers)
        return None if route is None else list(route)
    RouteTrees.route = replaying
best = cpu = first = None
for _ in range(spec["repeat"]):
    answers = iter(tape) if spec.get("free_routing") else None
    t, c = time.perf_counter(), time.process_time()
    r = run(scen, seed=1, cycles=spec["cycles"], responders=spec["responders"], prepared=prepared)
    wall, used = time.perf_counter() - t, time.process_time() - c
    first = wall if first is None else first
    best = wall if best is None else min(best, wall)
    cpu = used if cpu is None else min(cpu, used)
    if spec.get("free_routing") and r.digest != taped:
        sys.exit("the run with its routes read off the tape is not the run that made the tape")
print(json.dumps({"buildings": prepared.city.n_buildings, "roads": prepared.city.n_roads, "humans": r.humans,
                  "setup_s": setup, "first_s": first, "run_s": best, "cpu_s": cpu, "decisions": r.decisions,
                  "messages": r.messages,
                  "digest": r.digest, "score": r.score, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "taped_routes": len(tape) if spec.get("free_routing") else 0,
                  "tape_left": sum(1 for _ in answers) if spec.get("free_routing") else 0}))
"""


VC2006 = str(Path(__file__).resolve().parents[1] / "scenarios" / "vc2006.toml")


# run another checkout's package (``measure``'s ``tree``) instead of the installed one: an editable
# install's finder would otherwise win over sys.path
OTHER_TREE = r"""
import os, sys
sys.meta_path = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
sys.path.insert(0, os.environ["RESCUE_DES_TREE"])
"""


def measure(
    city,
    responders: str,
    cycles: int,
    repeat: int,
    kobe: str,
    civilians: int | None = None,
    inert=(),
    tree=None,
    free_routing: bool = False,
) -> dict:
    """One case in a process of its own; ``inert``: (module, class) pairs of agent kinds whose
    processes sleep from the start (they are placed, seen, buried and scored, but never act);
    ``tree``: a checkout whose ``rescue_des`` runs instead of this one (``compare_commits.py``);
    ``free_routing``: the timed runs take every route from a tape of an untimed run of the same
    case (the same run, digest checked, without the searches: what routing costs)."""
    spec = {"map": city, "responders": responders, "cycles": cycles, "repeat": repeat, "kobe": kobe, "vc2006": VC2006}
    spec["inert"] = [list(pair) for pair in inert]
    spec["free_routing"] = free_routing
    if civilians:
        spec["civilians"] = civilians
    code, env = CASE, None
    if tree is not None:
        code, env = OTHER_TREE + CASE, {**os.environ, "RESCUE_DES_TREE": str(tree)}
    out = subprocess.run([sys.executable, "-c", code, json.dumps(spec)], capture_output=True, text=True, env=env)
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise SystemExit(f"bench case {city} ({responders} responding) failed: {last}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def refuse(message: str) -> NoReturn:
    """A bad argument: one line on stderr and exit code 2, before any run."""
    print(message, file=sys.stderr)
    raise SystemExit(2)


def keep_best(results: dict, key, m: dict) -> dict:
    """Keep the round of least CPU time for ``key``, with the largest peak of its rounds."""
    best = results.get(key)
    peak = max(m["peak_mb"], best["peak_mb"]) if best else m["peak_mb"]
    if best is None or m["cpu_s"] < best["cpu_s"]:
        best = m
    results[key] = {**best, "peak_mb": peak}
    return results[key]


def vc_map_found() -> bool:
    from rescue_des.scenario import load_scenario

    return Path(load_scenario(VC2006).map.path or "", "node.bin").exists()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycles", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3, help="runs of each small case (the best counts)")
    ap.add_argument("--rounds", type=int, default=1, help="times over the whole list of cases, interleaved")
    ap.add_argument("--big", action="store_true", help="add the 50,000-building city with ~3,000 humans")
    ap.add_argument("--physics", action="store_true", help="add 1,000/5,000/20,000 buildings with nobody responding")
    ap.add_argument(
        "--kobe",
        default=str(find_map_folder(".", "kobe-legacy") or "kobe-legacy"),
        help="the Kobe map folder (default: found on the map search path)",
    )
    ap.error = lambda message: refuse(f"bench_engine.py: {message}")  # one line, not usage and error
    args = ap.parse_args()
    if args.rounds < 1 or args.repeat < 1:
        refuse("--rounds and --repeat: expected an integer of at least 1")
    # (label, city, responders, repeat, civilians)
    cases: list[tuple[str, object, str, int, int | None]] = [
        ("default", "default", "none", args.repeat, None),
        ("default", "default", "all", args.repeat, None),
    ]
    if Path(args.kobe, "node.bin").exists():
        cases += [("kobe", "kobe", "none", 1, None), ("kobe", "kobe", "all", 1, None)]
    if vc_map_found():  # the papers' map, when the map search path finds it (the papers' map's speed check)
        cases += [("vc2006", "vc2006", "none", args.repeat, None), ("vc2006", "vc2006", "all", args.repeat, None)]
    else:
        print("vc2006: skipped (its map folder vc-legacy is not on the map search path)")
    if args.physics:
        cases += [(str(n), n, "none", 1, None) for n in (1000, 5000, 20000)]
    cases += [("5000", 5000, "all", min(2, args.repeat), None), ("20000", 20000, "all", min(2, args.repeat), None)]
    if args.big:
        cases.append(("50000", 50000, "all", 1, 2941))
    print(
        f"{'city':>8} {'resp':>5} {'buildings':>9} {'roads':>6} {'humans':>6} {'setup s':>8} {'first s':>7} {'run s':>7} "
        f"{'cpu s':>7} {'cycles/s':>9} {'µs/cyc/bldg':>11} {'µs/human-cyc':>12} {'messages/s':>10} {'peak MB':>8}"
    )
    results: dict[tuple[str, str], dict] = {}
    for _ in range(args.rounds - 1):  # the earlier rounds; the last one prints
        for label, city, responders, repeat, civilians in cases:
            keep_best(
                results, (label, responders), measure(city, responders, args.cycles, repeat, args.kobe, civilians)
            )
    for label, city, responders, repeat, civilians in cases:
        m = keep_best(
            results, (label, responders), measure(city, responders, args.cycles, repeat, args.kobe, civilians)
        )
        per_cycle = m["run_s"] / args.cycles
        print(
            f"{label:>8} {responders:>5} {m['buildings']:>9} {m['roads']:>6} {m['humans']:>6} {m['setup_s']:>8.2f} "
            f"{m['first_s']:>7.2f} "
            f"{m['run_s']:>7.2f} {m['cpu_s']:>7.2f} {1 / per_cycle:>9.0f} {1e6 * per_cycle / m['buildings']:>11.2f} "
            f"{1e6 * per_cycle / m['humans']:>12.1f} {m['messages'] / m['run_s']:>10.0f} {m['peak_mb']:>8.0f}",
            flush=True,
        )
    none, every, big20 = results[("default", "none")], results[("default", "all")], results[("20000", "all")]
    r1 = every["run_s"] / none["run_s"]
    r2 = big20["run_s"] / every["run_s"]
    c1, c2 = every["cpu_s"] / none["cpu_s"], big20["cpu_s"] / every["cpu_s"]
    print()
    print(
        f"default, every responder ÷ nobody responding: {r1:.2f} wall, {c1:.2f} cpu  "
        f"(target ≤ 4: {'met' if r1 <= 4 else 'NOT met'})"
    )
    print(
        f"20,000 buildings ÷ default, every responder:  {r2:.2f} wall, {c2:.2f} cpu  "
        f"(target ≤ 6: {'met' if r2 <= 6 else 'NOT met'}); "
        f"peak {big20['peak_mb']:.0f} MB (target < 1024: {'met' if big20['peak_mb'] < 1024 else 'NOT met'})"
    )
    growth = [
        f"{label} ({m['humans']} humans) {1e6 * m['run_s'] / (m['humans'] * args.cycles):.1f}"
        for (label, responders), m in results.items()
        if responders == "all"
    ]
    print("cost growth, µs per human-cycle: " + " · ".join(growth))
    if ("50000", "all") in results:
        m = results[("50000", "all")]
        print(
            f"50,000 buildings, {m['humans']} humans, {args.cycles} cycles: {m['run_s']:.1f} s, {m['peak_mb']:.0f} MB"
        )


if __name__ == "__main__":
    main()
