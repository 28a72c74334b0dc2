"""What one choice is worth: uniform police, with one decision taken otherwise.

For each seed, a uniform run gives the baseline and its decisions (in event order, all police
together). Then, for a sample of those decisions, the same run is made again with that one
decision taken as the runner-up candidate (the second by value; every other decision as uniform
takes it: the greedy argmax, through the police's ``chooser`` hook) and its score compared with
the baseline's. A run whose forced decision is never reached (an index past the last decision)
is the baseline itself: its digest is checked equal, so the hook changes nothing else.

The spread of the differences says how much a single choice can move a run: if most are near
zero and a few are large (a fire that escapes or not), the order matters seed by seed, through
events no fixed α can foresee, and a learner's reward is mostly that noise.

    python bench/one_choice.py [SCENARIO] [--seeds 3] [--decisions 30] [--jobs 2]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from rescue_des.city.load import scenario_at
from rescue_des.engine import Simulation
from rescue_des.police.policy import choose

REPO = Path(__file__).resolve().parents[1]


def forced_run(target: str | None, seed: int, forced: int) -> dict:
    """The uniform run of ``seed`` with decision number ``forced`` (0-based, all police in event
    order) taken as its runner-up; -1 forces none."""
    sim = Simulation(scenario_at(target), seed=seed, police="uniform")
    count = [0]

    def chooser(police, candidates, features, values, reason):
        k = choose(values, police.rng)  # the greedy choice, as the police's own policy takes it
        if count[0] == forced and len(values) >= 2:
            k = int(np.argsort(-np.asarray(values), kind="stable")[1])
        count[0] += 1
        return k
        yield  # a generator that never waits

    for police in sim.police:
        police.chooser = chooser
    r = sim.run()
    return {
        "forced": forced,
        "score": r.score,
        "burnt": r.burnt_buildings,
        "decisions": r.decisions,
        "digest": r.digest,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", default=str(REPO / "scenarios" / "vc2006.toml"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--decisions", type=int, default=30, help="decisions forced per seed, spread over the run")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    from rescue_des import run

    scenario = scenario_at(args.scenario)
    diffs, burnt = [], []
    print(f"{scenario.name}: one decision taken as its runner-up, {args.decisions} per seed")
    print("| seed | baseline | decisions | forced runs | mean Δ | median |Δ| | |Δ| < 0.5 | |Δ| > 5 | min Δ | max Δ |")
    print("| --- " * 10 + "|")
    with ProcessPoolExecutor(args.jobs) as pool:
        for seed in range(1, args.seeds + 1):
            plain = run(scenario, seed=seed, police="uniform")
            hooked = forced_run(args.scenario, seed, -1)
            if hooked["digest"] != plain.digest:
                raise SystemExit(f"seed {seed}: the hook alone changed the run ({hooked['digest']} != {plain.digest})")
            picks = np.unique(np.linspace(0, plain.decisions - 1, args.decisions).round().astype(int)).tolist()
            runs = list(pool.map(forced_run, [args.scenario] * len(picks), [seed] * len(picks), picks))
            d = np.array([r["score"] - plain.score for r in runs])
            diffs += d.tolist()
            burnt += [r["burnt"] - plain.burnt_buildings for r in runs]
            print(
                f"| {seed} | {plain.score:.2f} | {plain.decisions} | {len(d)} | {d.mean():+.2f} | "
                f"{np.median(np.abs(d)):.2f} | {np.mean(np.abs(d) < 0.5):.0%} | {np.mean(np.abs(d) > 5):.0%} | "
                f"{d.min():+.2f} | {d.max():+.2f} |",
                flush=True,
            )
    d, b = np.array(diffs), np.array(burnt)
    big = np.abs(d) > 5
    print(
        f"\nall: {len(d)} forced runs, mean Δ {d.mean():+.2f}, median |Δ| {np.median(np.abs(d)):.2f}, "
        f"|Δ| < 0.5 in {np.mean(np.abs(d) < 0.5):.0%}, |Δ| > 5 in {np.mean(big):.0%}"
        + (f" (buildings burnt changed by {np.mean(np.abs(b[big])):.0f} on average there)" if big.any() else "")
    )


if __name__ == "__main__":
    main()
