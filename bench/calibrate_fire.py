"""Calibrate the fire model: how far fire spreads with no fire fighting.

Builds a synthetic ~1,300-building city (blocks of 4 × 4 lots on a 20 m pitch, 12 m streets
between blocks, mostly wood, mostly 1–3 floors), lights a few fire points and prints the buildings
burning (fieryness 1–3), burnt out (8) and ever on fire at cycles 50/100/200/300, averaged
over seeds. With ``--kobe DIR`` it runs the legacy Kobe map's geometry too.

    .venv/bin/python bench/calibrate_fire.py [--air-loss 0.06] [--seeds 16] [--fires 3] [--kobe DIR]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from rescue_des.hazards import fire

CHECKPOINTS = (50, 100, 200, 300)


def synthetic_city(rng: np.random.Generator, lots: int = 36, block: int = 4, pitch: float = 20.0, street: float = 12.0):
    """Centres, ground areas, perimeters, floors and materials of ``lots²`` buildings."""
    k = np.arange(lots)
    coord = k * pitch + (k // block) * street
    x, y = np.meshgrid(coord, coord)
    xy = np.column_stack([x.ravel(), y.ravel()]) + rng.uniform(-1.5, 1.5, (lots * lots, 2))
    n = len(xy)
    w = rng.uniform(8.0, 16.0, n)
    h = rng.uniform(8.0, 16.0, n)
    floors = rng.choice([1, 2, 3, 4, 6], size=n, p=[0.3, 0.45, 0.15, 0.07, 0.03])
    material = rng.choice(3, size=n, p=[0.75, 0.15, 0.10])
    return xy, w * h, 2 * (w + h), floors, material


def run(xy, area, perim, floors, material, fire_points, params, rng, cycles=300):
    weights = fire.neighbour_weights(xy, area, perim, params)
    walls = fire.wall_area(perim, floors, params)
    state = fire.init_fire(area, floors, material, None, params)
    state = fire.ignite(state, fire_points, params)
    rows = {}
    for cycle in range(1, cycles + 1):
        state = fire.step(state, weights, walls, params, rng)
        if cycle in CHECKPOINTS:
            f = state.fieryness
            burning = int(((f >= 1) & (f <= 3)).sum())
            burnt = int((f == 8).sum())
            ever = int(((f != 0) & (f != 4)).sum())
            rows[cycle] = (burning, burnt, ever)
    return rows


def report(name, runs, n):
    print(f"{name}: {n} buildings, mean over {len(runs)} seeds")
    print(f"{'cycle':>6} {'burning':>8} {'burnt':>8} {'ever':>8} {'ever %':>7}")
    for c in CHECKPOINTS:
        b, o, e = (np.mean([r[c][i] for r in runs]) for i in range(3))
        print(f"{c:>6} {b:>8.1f} {o:>8.1f} {e:>8.1f} {100 * e / n:>6.1f}%")
    final = np.array([r[CHECKPOINTS[-1]][2] for r in runs])
    spread = int((final > 0.1 * n).sum())
    print(
        f"runs where fire reached > 10 % of the buildings by cycle {CHECKPOINTS[-1]}: {spread}/{len(runs)};"
        f" ever on fire at {CHECKPOINTS[-1]} per run: {sorted(final.tolist())}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--air-loss", type=float, default=None, help="override FireParams.air_loss")
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--fires", type=int, default=3, help="fire points at cycle 1")
    ap.add_argument("--kobe", default=None, help="legacy map folder to run as well")
    args = ap.parse_args()
    params = fire.FireParams()
    if args.air_loss is not None:
        params = replace(params, air_loss=args.air_loss)
    print(f"air_loss = {params.air_loss}")
    t0 = time.perf_counter()
    runs = []
    for seed in range(args.seeds):
        rng = np.random.default_rng(seed)
        xy, area, perim, floors, material = synthetic_city(rng)
        points = rng.choice(len(xy), size=args.fires, replace=False)
        runs.append(run(xy, area, perim, floors, material, points, params, rng))
    report("synthetic grid", runs, len(xy))
    if args.kobe:
        from rescue_des.city.legacy import load_legacy

        city = load_legacy(args.kobe)
        runs = []
        for seed in range(args.seeds):
            rng = np.random.default_rng(seed)
            points = (
                city.population.fire_points if seed == 0 else rng.choice(city.n_buildings, args.fires, replace=False)
            )
            runs.append(
                run(
                    city.building_xy,
                    city.building_ground_area,
                    city.building_perimeter,
                    city.building_floors,
                    city.building_material,
                    points,
                    params,
                    rng,
                )
            )
        report(f"{city.name} (seed 0 uses its own fire points)", runs, city.n_buildings)
    print(f"({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
