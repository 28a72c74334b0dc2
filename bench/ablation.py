"""Do the police's choices matter? Mean score over seeds for nobody / no police / police clearing
in random order / uniform α / expert α (same seeds for every side).

Runs every (scenario, mode, seed) in one process and prints one table per scenario, with the
mean, the standard deviation and the civilians alive. A comparison runs all sides in one run.

    python bench/ablation.py [SCENARIO ...] [--seeds 1,2,3,4,5] [--kobe]
"""

from __future__ import annotations

import argparse

import numpy as np

from rescue_des import load_scenario, run
from rescue_des.city.mapsearch import find_map_folder
from rescue_des.scenario import parse_scenario

MODES = (
    ("nobody", "none", None, None),
    ("no police", "all", "none", None),
    ("random order", "all", "uniform", {"police.policy": "epsilon_greedy", "police.epsilon": 1.0}),
    ("uniform", "all", "uniform", None),
    ("expert", "all", "expert", None),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenarios", nargs="*", help="scenario files (default: the embedded city)")
    ap.add_argument("--seeds", default="1,2,3,4,5")
    ap.add_argument(
        "--kobe",
        nargs="?",
        const=str(find_map_folder(".", "kobe-legacy") or "kobe-legacy"),
        help="also Kobe (a folder; default: found on the map search path)",
    )
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    scenarios = [load_scenario(p) for p in args.scenarios] or [load_scenario(None)]
    if args.kobe:
        scenarios.append(parse_scenario({"name": "kobe", "map": {"format": "legacy", "path": args.kobe}}))
    for scen in scenarios:
        print(f"\n{scen.name}: seeds {seeds}")
        print(f"{'mode':>10} {'score':>8} {'sd':>6} {'civilians':>9} {'burnt':>6} {'blocked end':>11} {'decisions':>9}")
        for label, responders, police, changes in MODES:
            variant = scen.with_changes(**changes) if changes else scen
            rs = [run(variant, seed=s, responders=responders, police=police) for s in seeds]
            score = np.array([r.score for r in rs])
            print(
                f"{label:>10} {score.mean():8.2f} {score.std(ddof=1) if len(rs) > 1 else 0:6.2f} "
                f"{np.mean([r.civilians_alive for r in rs]):9.1f} {np.mean([r.burnt_buildings for r in rs]):6.1f} "
                f"{np.mean([r.blocked_roads_end for r in rs]):11.1f} {np.mean([r.decisions for r in rs]):9.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
