"""What the RL environment costs: a plain ``run`` against the same episode stepped through the env.

Per case, in this one process, alternating, best of ``--repeat``: a plain run (``police="uniform"``,
no recording), the ``RescueParallelEnv`` episode that chooses row 0 every step (the same run,
checked by digest), and an episode with random masked actions (another run, so its steps
differ). Both sides build their ``Simulation`` from the same prepared city and count it in their
time. Prints steps (decisions) per second and the env's cost over the plain run, in CPU time of
this process (the machine may be shared; wall time beside it). Target: ≤ 1.3×.

    python bench/bench_env.py [--repeat 3] [--cycles 300] [--seed 1] [--kobe]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from rescue_des import load_scenario
from rescue_des.city.mapsearch import find_map_folder
from rescue_des.engine import Simulation
from rescue_des.rl import RescueParallelEnv
from rescue_des.rl.episode import prepare

KOBE = find_map_folder(".", "kobe-legacy") or Path("kobe-legacy")  # on the map search path


def clock() -> tuple[float, float]:
    return time.process_time(), time.perf_counter()


def since(start: tuple[float, float]) -> tuple[float, float]:
    """(CPU s, wall s) since ``start``."""
    cpu, wall = clock()
    return cpu - start[0], wall - start[1]


def episode(env: RescueParallelEnv, seed: int, rng: np.random.Generator | None) -> tuple[tuple[float, float], int]:
    """((CPU s, wall s), steps) of one episode; row 0 when ``rng`` is None, else a random masked row."""
    t = clock()
    obs, infos = env.reset(seed=seed)
    steps = 0
    while env.agents:
        actions = {}
        for a in env.agents:
            if infos[a]["acting"]:
                actions[a] = 0 if rng is None else int(rng.choice(np.flatnonzero(obs[a]["action_mask"])))
        obs, _, _, _, infos = env.step(actions)
        steps += 1
    return since(t), steps


def bench(name: str, scenario, args) -> str:
    prepared = prepare(scenario)
    env = RescueParallelEnv(scenario, cycles=args.cycles, prepared=prepared)
    best = {side: (np.inf, np.inf) for side in ("run", "uniform", "random")}
    steps = {}
    for k in range(args.repeat):
        t = clock()
        plain = Simulation(scenario, seed=args.seed, cycles=args.cycles, police="uniform", prepared=prepared).run()
        best["run"] = min(best["run"], since(t))
        steps["run"] = plain.decisions
        took, steps["uniform"] = episode(env, args.seed, None)
        best["uniform"] = min(best["uniform"], took)
        if env.result.digest != plain.digest:
            raise SystemExit(f"{name}: the uniform episode is not the plain run (digest differs)")
        took, steps["random"] = episode(env, args.seed, np.random.default_rng(k))
        best["random"] = min(best["random"], took)
    labels = {"run": "plain `run`", "uniform": "env, row 0 (the same run)", "random": "env, random masked rows"}
    base = best["run"][0]
    rows = []
    for side, label in labels.items():
        cpu, wall = best[side]
        rows.append(
            f"| {name} | {label} | {cpu:.2f} | {wall:.2f} | {steps[side]} | {steps[side] / cpu:.0f} | {cpu / base:.2f} |"
        )
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cycles", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--kobe", action="store_true", help="also the Kobe map (kobe-legacy, found on the map search path)")
    args = ap.parse_args()
    cases = [("default", load_scenario(None))]
    if args.kobe:
        if not (KOBE / "node.bin").exists():
            raise SystemExit(f"{KOBE} not found")
        from rescue_des.scenario import parse_scenario

        cases.append(("Kobe", parse_scenario({"name": "kobe", "map": {"format": "legacy", "path": str(KOBE)}})))
    print(f"{args.cycles} cycles, seed {args.seed}, best of {args.repeat}\n")
    print("| city | side | CPU s | wall s | steps | steps/s (CPU) | CPU ratio |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, scenario in cases:
        print(bench(name, scenario, args))


if __name__ == "__main__":
    main()
