"""What a worker gains by keeping the prepared city between runs of one map (``city.cache``).

A landscape, a learning chain and ``reproduce`` run one map hundreds of times in a few workers.
Each seed here runs twice in a row: once after letting every kept city go (what every run paid
before: load or generate the map, its paths, partitions and the tables of ``PreparedCity.memo``)
and once on the kept city, the fresh side first on odd seeds and second on even ones; both must
give the same event digest. Prints
the per-run times (best over seeds, CPU s) and their ratio.

    python bench/bench_kept_city.py [--seeds 5] [--cycles 300]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from rescue_des.city.cache import forget_cities  # noqa: E402 - after the path is set
from rescue_des.errors import RescueDesError  # noqa: E402
from rescue_des.runner import run  # noqa: E402
from rescue_des.scenario import load_scenario  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--cycles", type=int, default=300)
    args = ap.parse_args()
    cases = [("default", None), ("vc2006", str(REPO / "scenarios" / "vc2006.toml"))]
    print(f"{'scenario':>9} {'runs':>5} {'fresh city s':>12} {'kept city s':>11} {'kept ÷ fresh':>12}  digests")
    for label, path in cases:
        scenario = load_scenario(path)
        try:
            run(scenario, seed=1, cycles=1)
        except RescueDesError as exc:  # the papers' map is not on the search path: say so, go on
            print(f"{label:>9}: skipped ({exc})")
            continue
        fresh, kept, same = [], [], True
        for seed in range(1, args.seeds + 1):
            digests = []
            for side in ("fresh", "kept") if seed % 2 else ("kept", "fresh"):  # alternate which goes first
                if side == "fresh":
                    forget_cities()
                t = time.process_time()
                digests.append(run(scenario, seed=seed, cycles=args.cycles).digest)
                (fresh if side == "fresh" else kept).append(time.process_time() - t)
            same &= digests[0] == digests[1]
        print(
            f"{label:>9} {args.seeds:>5} {min(fresh):>12.3f} {min(kept):>11.3f} {min(kept) / min(fresh):>12.3f}  "
            f"{'equal' if same else 'DIFFER'}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
