"""What the police's choices turn on, pooled over seeds: the README's "What the choices turn on" table.

Runs the scenario on each seed with α = 1 (or ``--police``), records MCAP into a temporary
folder, and pools the decisions of every run through ``analysis.sensitivity``: per feature, the
share of the scored decisions in which it tells the candidates apart, and how often its α × 5
or × 0.05 would have changed the choice; the share of them in which any need feature (locked or
buried agents, civilians, requests) tells them apart; and the share of the readable decisions
with five or more candidates (the recording keeps the top five).

With ``--alphas FILE`` (an α file, as ``landscape --alphas`` takes) or ``--alphas family`` (the
landscape's default family), it also prints, per α row, the share of the recorded choices that
row's α would have changed (``analysis.sensitivity.changed_by``).

    python bench/choices.py [SCENARIO ...] [--seeds 5] [--police uniform] [--alphas FILE|family]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from rescue_des import analysis, run
from rescue_des.analysis.sensitivity import ScoredDecisions, changed_by, decision_rows, decision_sensitivity
from rescue_des.city.load import scenario_at
from rescue_des.errors import RescueDesError
from rescue_des.landscape import default_family, read_alpha_file
from rescue_des.police.features import FEATURE_NAMES

REPO = Path(__file__).resolve().parents[1]
NEEDS = FEATURE_NAMES[3:]  # the counts: ambulances, fire brigades, police, civilians, requests


def pooled_rows(scenario, seeds: range, police: str, folder: Path) -> list[dict]:
    rows: list[dict] = []
    for seed in seeds:
        mcap = folder / f"{scenario.name}-{seed}.mcap"
        run(scenario, seed=seed, police=police, mcap=mcap)
        rows += decision_rows(analysis.load(mcap).decisions)
    return rows


def share_at_cap(recorded: dict[str, int]) -> float:
    """Share of the readable decisions that recorded as many candidates as any (the cap: that
    many or more)."""
    if not recorded:
        return float("nan")
    cap = max(recorded, key=int)
    return recorded[cap] / sum(recorded.values())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "scenarios", nargs="*", help="scenario files or map folders (default: vc2006, vc2006_belbic, default city)"
    )
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--police", default="uniform")
    ap.add_argument(
        "--alphas",
        metavar="FILE",
        help="an α file (as landscape --alphas), or 'family' for the landscape's default family: "
        "print, per row, the share of the recorded choices its α would have changed",
    )
    args = ap.parse_args()
    alpha_rows = None
    if args.alphas:
        alpha_rows = default_family() if args.alphas == "family" else read_alpha_file(args.alphas)
    targets = args.scenarios or [REPO / "scenarios" / "vc2006.toml", REPO / "scenarios" / "vc2006_belbic.toml", None]
    print(
        "| scenario | decisions (scored) | five or more candidates (of the readable) | "
        + " | ".join(f"{f} ×5 / ×0.05" for f in FEATURE_NAMES[:3])
        + " | differs: "
        + ", ".join(NEEDS)
        + " | any need differs |"
    )
    print("| --- " * 8 + "|")
    changes: list[tuple[str, dict[str, float | None]]] = []

    def pct(x):
        return "–" if x is None else f"{100 * x:.0f} %"

    with tempfile.TemporaryDirectory() as tmp:
        for target in targets:
            try:
                scenario = scenario_at(target)
                rows = pooled_rows(scenario, range(1, args.seeds + 1), args.police, Path(tmp))
            except RescueDesError as exc:  # a map not on this machine: say so and go on
                print(f"| {target}: skipped ({exc}) |")
                continue
            s = decision_sensitivity(rows)
            f = s["features"]
            full = share_at_cap(s["recorded_candidates"])

            dist = " | ".join(
                f"{pct(f[n]['changed']['x5'])} / {pct(f[n]['changed']['x0.05'])}" for n in FEATURE_NAMES[:3]
            )
            needs = ", ".join(pct(f[n]["differs"]) for n in NEEDS)
            print(
                f"| {scenario.name} | {s['decisions']} ({s['scored']}) | {pct(full)} | {dist} | {needs} "
                f"| {pct(s['needs_differ'])} |",
                flush=True,
            )
            if alpha_rows:
                decisions = ScoredDecisions(rows)
                changes.append((scenario.name, {r.name: changed_by(decisions, r.alpha)["changed"] for r in alpha_rows}))
    if alpha_rows:
        print()
        print("| α row | " + " | ".join(f"{name}: choices changed" for name, _ in changes) + " |")
        print("| --- " * (1 + len(changes)) + "|")
        for r in alpha_rows:
            print(f"| {r.name} | " + " | ".join(pct(shares[r.name]) for _, shares in changes) + " |")


if __name__ == "__main__":
    main()
