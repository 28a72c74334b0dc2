"""Search the α space harder than the landscape's family: the cross-entropy method on paired seeds.

The landscape (``rescue-des landscape``) ranks a fixed family of about forty α vectors. Whether
*any* fixed α beats uniform by much on a map is a question a family cannot settle; a search
can come closer. Each generation draws ``--population`` α vectors log-normally around the
current mean (ln α ~ N(μ, σ²) per feature; the first generation is centred on α = 1), runs each
on the same ``--seeds`` training seeds as uniform (paired: the same disasters), and moves μ and
σ toward the ``--elite`` vectors of largest mean paired gain over uniform. The generation's mean
α itself runs too, so the table shows where the search stands, not only its luckiest draw
(in the first generation that is α = 1: uniform again). Every α is rounded to four decimals,
which is what runs and what the α file holds; the mean and spread move with the unrounded draws.

Selecting the best of many on a few seeds flatters it (the winner's curse), so at the end the
``--check`` best vectors of the whole search (by training gain) run again, with uniform, on
``--seeds`` fresh seeds (the landscape's ``--seed-start`` numbering, after the training seeds):
that paired gain and its p are the honest figure. The checked vectors are written as an α file
(``--alphas-out``) that ``rescue-des landscape --alphas`` takes.

    python bench/search_alpha.py scenarios/vc2006.toml --seeds 10 --generations 5 --jobs 2
    python bench/search_alpha.py SCENARIO --scheduler tcp://HOST:8786   # on a Dask cluster
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from rescue_des.atomic import write_json_atomic  # noqa: E402 - after the path is set
from rescue_des.errors import Interrupted, RescueDesError  # noqa: E402
from rescue_des.experiments import run_tasks  # noqa: E402
from rescue_des.landscape import SHORT, Cell, Row, landscape_seeds, paired_interval, reference_rows, run_cell  # noqa: E402
from rescue_des.police.features import N_FEATURES  # noqa: E402
from rescue_des.scenario import load_scenario  # noqa: E402

SIGMA_FLOOR = 0.15  # ln units: the search keeps looking at least ±16 % around its mean


def evaluate(
    scenario, rows: list[Row], seeds: list[int], jobs: int, cycles: int | None, scheduler: str | None = None
) -> dict[str, list[float]]:
    """Scores per row name, in seed order (every row on every seed, in parallel)."""
    cells = [Cell(scenario, row, s, cycles) for row in rows for s in seeds]
    scores: dict[str, dict[int, float]] = {row.name: {} for row in rows}
    for k, result in run_tasks(run_cell, cells, jobs=jobs, scheduler=scheduler):
        scores[cells[k].row.name][cells[k].seed] = result["score"]
    return {name: [by_seed[s] for s in seeds] for name, by_seed in scores.items()}


def alpha_text(alpha: np.ndarray) -> str:
    return " ".join(f"{s}={a:.2g}" for s, a in zip(SHORT, alpha, strict=True))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario")
    ap.add_argument("--seeds", type=int, default=10, help="training seeds, and as many fresh ones for the check")
    ap.add_argument("--generations", type=int, default=5)
    ap.add_argument("--population", type=int, default=12, help="α vectors drawn per generation")
    ap.add_argument("--elite", type=int, default=4, help="best vectors that move the search")
    ap.add_argument("--sigma", type=float, default=1.0, help="first spread of ln α (1.0: factors of e)")
    ap.add_argument("--check", type=int, default=3, help="best vectors re-run on fresh seeds")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address, or 'local' (as landscape's)")
    ap.add_argument("--cycles", type=int, default=None)
    ap.add_argument("--search-seed", type=int, default=2026, help="seed of the search's own draws")
    ap.add_argument("--alphas-out", default="out/search_alpha.json")
    args = ap.parse_args()
    for name, low in (("seeds", 2), ("generations", 1), ("population", 2), ("elite", 2), ("check", 1), ("jobs", 1)):
        if getattr(args, name) < low:
            ap.error(f"--{name} must be at least {low}, got {getattr(args, name)}")
    if args.elite > args.population:
        ap.error(f"--elite ({args.elite}) must not exceed --population ({args.population})")
    if not args.sigma > 0:
        ap.error(f"--sigma must be above 0, got {args.sigma}")

    scenario = load_scenario(args.scenario)
    train = landscape_seeds(scenario, args.seeds)
    fresh = landscape_seeds(scenario, args.seeds, start=args.seeds + 1)
    uniform = reference_rows()[0]
    rng = np.random.default_rng(args.search_seed)
    mu, sigma = np.zeros(N_FEATURES), np.full(N_FEATURES, args.sigma)
    t0 = time.perf_counter()
    base = evaluate(scenario, [uniform], train, args.jobs, args.cycles, args.scheduler)[uniform.name]
    print(f"{scenario.name}: uniform on training seeds {train[0]}…: mean {np.mean(base):.2f}", flush=True)
    tried: list[tuple[float, float, np.ndarray]] = []  # (training gain, p, α)
    for g in range(1, args.generations + 1):
        logs = [mu.copy()] + [mu + sigma * rng.standard_normal(N_FEATURES) for _ in range(args.population)]
        alphas = [np.exp(x).round(4) for x in logs]
        rows = [
            Row(f"g{g} mean" if k == 0 else f"g{g} #{k}", "fixed", tuple(map(float, a))) for k, a in enumerate(alphas)
        ]
        scores = evaluate(scenario, rows, train, args.jobs, args.cycles, args.scheduler)
        gains = []
        for row, alpha in zip(rows, alphas, strict=True):
            gain, _, _, p = paired_interval(scores[row.name], base)
            gains.append(gain)
            tried.append((gain, p, alpha))
        draws = np.argsort(-np.array(gains[1:]), kind="stable")[: args.elite] + 1
        elite = np.array([logs[k] for k in draws])
        mu = elite.mean(axis=0)
        sigma = np.maximum(elite.std(axis=0, ddof=1), SIGMA_FLOOR)
        best = int(np.argmax(gains))
        print(
            f"generation {g}: mean α {gains[0]:+.2f} · best draw {gains[best]:+.2f} ({rows[best].name}) · "
            f"draws' median {np.median(gains[1:]):+.2f} · σ {sigma.mean():.2f} · {time.perf_counter() - t0:.0f} s",
            flush=True,
        )
    tried.sort(key=lambda t: -t[0])
    picked = tried[: args.check]
    rows = [Row(f"search best {k + 1}", "fixed", tuple(map(float, a))) for k, (_, _, a) in enumerate(picked)]
    scores = evaluate(scenario, [uniform, *rows], fresh, args.jobs, args.cycles, args.scheduler)
    print(f"\nfresh seeds {fresh[0]}… ({len(fresh)}): uniform mean {np.mean(scores[uniform.name]):.2f}")
    print(f"{'row':<15} {'train gain':>10} {'train p':>8} {'fresh gain':>10} {'95 % interval':>17} {'fresh p':>8}  α")
    for row, (gain, p, alpha) in zip(rows, picked, strict=True):
        d, lo, hi, fp = paired_interval(scores[row.name], scores[uniform.name])
        print(
            f"{row.name:<15} {gain:>+10.2f} {p:>8.3f} {d:>+10.2f} {f'{lo:+.2f} … {hi:+.2f}':>17} {fp:>8.3f}  {alpha_text(alpha)}"
        )
    out = Path(args.alphas_out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out, [{"name": r.name, "alpha": list(r.alpha)} for r in rows])
    print(f"\n{len(tried)} vectors tried on {len(train)} seeds, {time.perf_counter() - t0:.0f} s; checked α: {out}")
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except (RescueDesError, Interrupted) as exc:  # bad input or Ctrl-C: one line, no traceback
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(130 if isinstance(exc, Interrupted) else 2) from None
