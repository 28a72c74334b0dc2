"""Before and after: the same runs on an earlier commit and on this checkout, interleaved.

A shared machine's speed swings by a fifth from one hour to the next, so two bench runs made
apart do not compare; this script checks the earlier commit out in a temporary git worktree and
runs every case on both sides in turn, each in a process of its own on one prepared city, and
keeps each side's best CPU time over the rounds. Scores and digests are printed too: a speed-up
that changed what happens shows there.

    python bench/compare_commits.py BASE [--cases default:none,default:all,20000:all] [--rounds 3]

A case is ``CITY:RESPONDERS``: CITY ``default`` (the embedded scenario), ``vc2006`` (the papers'
Virtual City, when the map search path finds ``vc-legacy``) or a building count (a generated
city with the population ``bench/bench_engine.py`` gives it); RESPONDERS ``all`` or ``none``.
The speed ratios (see bench_engine.py) are printed for each side when their cases are there.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
from bench_engine import measure, refuse, vc_map_found  # noqa: E402  (the benches' one way to run a case)


def parse_cases(text: str) -> list[tuple[str, str]]:
    cases = []
    for part in text.split(","):
        city, _, responders = part.partition(":")
        if not (city in ("default", "vc2006") or city.isdigit()) or responders not in ("all", "none"):
            refuse(f"--cases: {part!r} is not CITY:RESPONDERS (CITY default, vc2006 or a building count; all or none)")
        if city == "vc2006" and not vc_map_found():
            refuse("--cases: vc2006: its map folder vc-legacy is not on the map search path (RESCUE_DES_MAPS)")
        cases.append((city, responders))
    return cases


def run_case(tree: Path, city: str, responders: str) -> dict:
    """The best of a few runs on one prepared city (of 2 for 5,000 buildings and more; the first
    run also builds the city's tables)."""
    big = city.isdigit() and int(city) >= 5000
    return measure(int(city) if city.isdigit() else city, responders, 300, 2 if big else 4, "", tree=tree)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("base", help="the earlier commit (any git revision)")
    ap.add_argument("--cases", default="default:none,default:all,20000:all")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of both sides; each side's best counts")
    ap.error = lambda message: refuse(f"compare_commits.py: {message}")  # one line, not usage and error
    args = ap.parse_args()
    cases = parse_cases(args.cases)
    if args.rounds < 1:
        refuse("--rounds: expected an integer of at least 1")
    rev = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--verify", args.base + "^{commit}"], capture_output=True, text=True
    )
    if rev.returncode != 0:
        refuse(f"base: {args.base!r} is not a commit of {REPO}")
    with tempfile.TemporaryDirectory() as tmp:
        base_tree = Path(tmp) / "base"
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(base_tree), rev.stdout.strip()],
            check=True,
        )
        try:
            sides = {"base": base_tree, "this": REPO}
            best: dict[tuple[str, str, str], dict] = {}
            print(f"{'case':>14} {'base cpu s':>10} {'this cpu s':>10} {'ratio':>6}  scores (base / this)  digests")
            for city, responders in cases:
                for _ in range(args.rounds):
                    for side, tree in sides.items():
                        m = run_case(tree, city, responders)
                        key = (city, responders, side)
                        if key not in best or m["cpu_s"] < best[key]["cpu_s"]:
                            best[key] = m
                b, t = best[(city, responders, "base")], best[(city, responders, "this")]
                print(
                    f"{city + ':' + responders:>14} {b['cpu_s']:>10.2f} {t['cpu_s']:>10.2f} {t['cpu_s'] / b['cpu_s']:>6.3f}  "
                    f"{b['score']:.2f} / {t['score']:.2f}  {b['digest'][:8]} / {t['digest'][:8]}",
                    flush=True,
                )
            for side in sides:
                got = {k[:2]: v["cpu_s"] for k, v in best.items() if k[2] == side}
                parts = []
                if ("default", "none") in got and ("default", "all") in got:
                    parts.append(f"every ÷ nobody {got[('default', 'all')] / got[('default', 'none')]:.2f}")
                if ("20000", "all") in got and ("default", "all") in got:
                    parts.append(f"20,000 ÷ default {got[('20000', 'all')] / got[('default', 'all')]:.2f}")
                if parts:
                    print(f"{side}: " + ", ".join(parts))
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(base_tree)], check=False)


if __name__ == "__main__":
    main()
