"""What the police's choices turn on, pooled over seeds: the README's "What the choices turn on" table.

Runs the scenario on each seed with α = 1 (or ``--police``), records MCAP into a temporary
folder, and pools the decisions of every run through ``analysis.sensitivity``: per feature, the
share of decisions in which it tells the candidates apart, and how often its α × 5 or × 0.05
would have changed the choice; and the share of decisions in which any need feature (locked or
buried agents, civilians, requests) tells them apart.

    python bench/choices.py [SCENARIO ...] [--seeds 5] [--police uniform]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from rescue_des import analysis, run
from rescue_des.analysis.sensitivity import decision_sensitivity
from rescue_des.errors import RescueDesError
from rescue_des.police.features import FEATURE_NAMES
from rescue_des.scenario import scenario_at

REPO = Path(__file__).resolve().parents[1]
NEEDS = FEATURE_NAMES[3:]  # the counts: ambulances, fire brigades, police, civilians, requests


def pooled_rows(scenario, seeds: range, police: str, folder: Path) -> list[dict]:
    rows: list[dict] = []
    for seed in seeds:
        mcap = folder / f"{scenario.name}-{seed}.mcap"
        run(scenario, seed=seed, police=police, mcap=mcap)
        table = analysis.load(mcap).decisions
        if table.num_rows:
            rows += table.select(["alpha", "candidates", "features", "chosen_path"]).to_pylist()
    return rows


def any_need_differs(rows: list[dict]) -> tuple[float, float]:
    """(share of decisions with two or more recorded candidates in which a need feature differs,
    share of all decisions with five recorded: the recording's cap, so five or more candidates)."""
    full = [len(r["features"] or ()) >= 5 for r in rows]
    spreads = [np.ptp(np.asarray(r["features"], float), axis=0) for r in rows if len(r["features"] or ()) >= 2]
    need = [bool((s[3:] > 1e-4).any()) for s in spreads]
    return (float(np.mean(need)) if need else float("nan")), (float(np.mean(full)) if full else float("nan"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "scenarios", nargs="*", help="scenario files or map folders (default: vc2006, vc2006_belbic, default city)"
    )
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--police", default="uniform")
    args = ap.parse_args()
    targets = args.scenarios or [REPO / "scenarios" / "vc2006.toml", REPO / "scenarios" / "vc2006_belbic.toml", None]
    print(
        "| scenario (scored decisions) | five or more candidates | "
        + " | ".join(f"{f} ×5 / ×0.05" for f in FEATURE_NAMES[:3])
        + " | differs: "
        + ", ".join(NEEDS)
        + " | any need differs |"
    )
    print("| --- " * 7 + "|")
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
            need, full = any_need_differs(rows)

            def pct(x):
                return "–" if x is None else f"{100 * x:.0f} %"

            dist = " | ".join(
                f"{pct(f[n]['changed']['x5'])} / {pct(f[n]['changed']['x0.05'])}" for n in FEATURE_NAMES[:3]
            )
            needs = ", ".join(pct(f[n]["differs"]) for n in NEEDS)
            print(f"| {scenario.name} ({s['scored']}) | {pct(full)} | {dist} | {needs} | {pct(need)} |", flush=True)


if __name__ == "__main__":
    main()
