"""The long fuzz run: mutated inputs of every kind, and how each was received.

    python bench/fuzz.py --cases 10000          # about 15 minutes on 2 cores for the inputs,
                                                # and a few seconds per command-line case
    python bench/fuzz.py --cases 200 --kind "disk full" --kind signal

Cases go round the kinds of ``tests/fuzz_cases.py`` (scenario TOML, legacy .bin files,
gisini.txt, map.gml, scenario.xml, coefficient stores, .mcap recordings, and the command line on
a disk that fills and under a signal); case i of the run uses ``random.Random(f"{seed}:{i}")``, so
``--seed S --only I`` replays one (with the same ``--kind`` list). Prints the count per kind and
outcome (ok, one-line error, traceback, hang), then the first traceback or hang of each kind;
exits 1 if there was any. A command-line case has at least ``PROCESS_TIME_BOUND_S``.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.fuzz_cases import KINDS, PROCESS_TIME_BOUND_S, TIME_BOUND_S, Bases, outcome  # noqa: E402 - after the path is set

OUTCOMES = ("ok", "error", "traceback", "hang")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000, help="cases in all, spread over the kinds")
    parser.add_argument("--seed", default="0", help="seed of the run")
    parser.add_argument("--only", type=int, default=None, help="run case I alone (to replay it)")
    parser.add_argument("--time-bound", type=float, default=TIME_BOUND_S, help="seconds per case before a hang")
    parser.add_argument("--kind", action="append", choices=list(KINDS), help="only these kinds (repeatable)")
    args = parser.parse_args()
    kinds = [KINDS[name] for name in args.kind] if args.kind else list(KINDS.values())
    counts: dict[str, Counter] = {k.name: Counter() for k in kinds}
    first: dict[str, str] = {}
    started = time.perf_counter()
    indices = [args.only] if args.only is not None else range(args.cases)
    with tempfile.TemporaryDirectory() as tmp:
        bases = Bases(Path(tmp) / "bases")
        for i in indices:
            kind = kinds[i % len(kinds)]
            path = bases.case(kind, random.Random(f"{args.seed}:{i}"), Path(tmp) / "case")
            bound = max(args.time_bound, PROCESS_TIME_BOUND_S) if kind.process else args.time_bound
            result, detail = outcome(kind.load, path, bound)
            counts[kind.name][result] += 1
            if result in ("traceback", "hang") and kind.name not in first:
                first[kind.name] = f"case {i} (--seed {args.seed} --only {i}): {detail}"
            if args.only is not None:
                print(result, detail)
    wall = time.perf_counter() - started
    print(f"| input | cases | {' | '.join(OUTCOMES)} |")
    print("| --- | --- |" + " --- |" * len(OUTCOMES))
    total = Counter()
    for name, c in counts.items():
        total.update(c)
        print(f"| {name} | {sum(c.values())} | " + " | ".join(str(c[o]) for o in OUTCOMES) + " |")
    print(f"| all | {sum(total.values())} | " + " | ".join(str(total[o]) for o in OUTCOMES) + " |")
    print(f"\n{sum(total.values())} cases in {wall:.0f} s (seed {args.seed}, {args.time_bound:g} s per case)")
    for name, text in first.items():
        print(f"\n{name}: {text}")
    return 1 if total["traceback"] or total["hang"] else 0


if __name__ == "__main__":
    sys.exit(main())
