"""Before and after: the same runs on an earlier commit and on this checkout, interleaved.

A shared machine's speed swings by a fifth from one hour to the next, so two bench runs made
apart do not compare; this script checks the earlier commit out in a temporary git worktree and
runs every case on both sides in turn, each in a process of its own on one prepared city, and
keeps each side's best CPU time over the rounds. Scores and digests are printed too: a speed-up
that changed what happens shows there.

    python bench/compare_commits.py BASE [--cases default:none,default:all,20000:all] [--rounds 3]

A case is ``CITY:RESPONDERS``: CITY ``default`` (the embedded scenario) or a building count (a
generated city with the population ``bench/bench_engine.py`` gives it); RESPONDERS ``all`` or
``none``. The ratios of issue 11 are printed for each side when their cases are there.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CASE = r"""
import json, os, sys, time
# this tree's package, not the one installed in the environment (an editable install's finder
# would otherwise win over sys.path)
sys.meta_path = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
sys.path.insert(0, os.environ["TREE"])
from rescue_des import load_scenario, run
from rescue_des.city.load import load_city
from rescue_des.city.prepared import prepare_city
from rescue_des.scenario import parse_scenario
city, responders, repeat = sys.argv[1], sys.argv[2], int(sys.argv[3])
if city == "default":
    scen = load_scenario(None)
else:
    n = int(city)
    scen = parse_scenario({"name": f"gen{n}", "map": {"format": "generated", "generate": {"buildings": n}},
                           "population": {"civilians": n // 18, "fire_brigades": 10, "police_forces": 10,
                                          "ambulance_teams": 8, "fire_points": max(5, n // 260)}})
prepared = prepare_city(load_city(scen), scen.police.free_police, seed=scen.map.generate.seed)
run(scen, seed=1, cycles=300, responders=responders, prepared=prepared)  # builds the city's tables
best = None
for _ in range(repeat):
    t = time.process_time()
    r = run(scen, seed=1, cycles=300, responders=responders, prepared=prepared)
    used = time.process_time() - t
    best = used if best is None else min(best, used)
print(json.dumps({"cpu": best, "score": r.score, "digest": r.digest[:8]}))
"""


def parse_cases(text: str) -> list[tuple[str, str]]:
    cases = []
    for part in text.split(","):
        city, _, responders = part.partition(":")
        if not (city == "default" or city.isdigit()) or responders not in ("all", "none"):
            raise SystemExit(
                f"--cases: {part!r} is not CITY:RESPONDERS (CITY default or a building count; all or none)"
            )
        cases.append((city, responders))
    return cases


def measure(tree: Path, city: str, responders: str) -> dict:
    repeat = "1" if city != "default" and int(city) >= 5000 else "3"
    env = {**os.environ, "TREE": str(tree)}
    out = subprocess.run(
        [sys.executable, "-c", CASE, city, responders, repeat], capture_output=True, text=True, env=env
    )
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise SystemExit(f"case {city}:{responders} failed in {tree}: {last}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("base", help="the earlier commit (any git revision)")
    ap.add_argument("--cases", default="default:none,default:all,20000:all")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of both sides; each side's best counts")
    args = ap.parse_args()
    cases = parse_cases(args.cases)
    if args.rounds < 1:
        raise SystemExit("--rounds: expected an integer of at least 1")
    rev = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--verify", args.base + "^{commit}"], capture_output=True, text=True
    )
    if rev.returncode != 0:
        raise SystemExit(f"base: {args.base!r} is not a commit of {REPO}")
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
                        m = measure(tree, city, responders)
                        key = (city, responders, side)
                        if key not in best or m["cpu"] < best[key]["cpu"]:
                            best[key] = m
                b, t = best[(city, responders, "base")], best[(city, responders, "this")]
                print(
                    f"{city + ':' + responders:>14} {b['cpu']:>10.2f} {t['cpu']:>10.2f} {t['cpu'] / b['cpu']:>6.3f}  "
                    f"{b['score']:.2f} / {t['score']:.2f}  {b['digest']} / {t['digest']}",
                    flush=True,
                )
            for side in sides:
                got = {k[:2]: v["cpu"] for k, v in best.items() if k[2] == side}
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
