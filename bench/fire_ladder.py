"""The fire ladder: how many buildings a fire takes when N brigades reach it T cycles late.

The police's order can only matter for fire if the answer climbs steeply with T: one brigade
stops a fresh small fire, a fire left alone for a while needs several and spreads meanwhile.
For each of the map's fire points (or ``--points`` random buildings) it lights that one
building at cycle 1, puts N fire brigades at its entrance with nothing else on the map (no
quake, no other people), wakes them at cycle T, and counts the buildings that were ever on
fire by ``--cycles``. Prints the mean per (T, N) and the share of fires that escaped
(more than ``--escaped`` buildings). Both sides of every comparison run in this one process.

    python bench/fire_ladder.py [SCENARIO] [--delays 3,10,20,30] [--brigades 1,2,4] [--cycles 150] [--set KEY=VALUE]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from rescue_des import engine, load_scenario
from rescue_des.city.load import load_city
from rescue_des.city.prepared import prepare_city
from rescue_des.engine import Simulation, fire_params_for


def ladder_cell(scenario, city, building: int, delay: int, brigades: int, cycles: int) -> int:
    """Buildings ever on fire when ``brigades`` wake at cycle ``delay`` beside one burning building."""
    entrance = int(city.building_entrance[building])
    z = np.zeros(0, np.int64)
    pop = replace(
        city.population,
        civilians=z,
        police_forces=z,
        ambulance_teams=z,
        fire_brigades=np.full(brigades, entrance, np.int64),
        fire_points=np.array([building], np.int64),
    )
    one = replace(city, population=pop, initial_block_width=None)
    quiet = {"disaster.intensity": 0.0, "disaster.random_ignition_rate": 0.0}  # that one fire alone
    scen = scenario.with_changes(**quiet, **{"run.agents_start_cycle": delay})
    sim = Simulation(scen, seed=1, cycles=cycles, prepared=prepare_city(one, 0, seed=1))
    sim.run()
    f = sim.world.fire_state.fieryness
    return int(np.count_nonzero((f != 0) & (f != 4)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", help="scenario file (default: the embedded city)")
    ap.add_argument("--delays", default="3,10,20,30")
    ap.add_argument("--brigades", default="1,2,4")
    ap.add_argument("--cycles", type=int, default=150)
    ap.add_argument("--points", type=int, default=0, help="random buildings instead of the map's fire points")
    ap.add_argument("--escaped", type=int, default=20, help="a fire that took more buildings than this escaped")
    ap.add_argument("--set", action="append", default=[], help="a fire model figure, e.g. --set air_loss=0.05")
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    figures = {k: float(v) for k, v in (kv.split("=") for kv in args.set)}
    params = replace(fire_params_for(scenario), **figures)  # the scenario's air loss unless --set
    engine.fire_params_for = lambda _scenario: params  # every run of this bench takes these figures
    city = load_city(scenario)
    points = city.population.fire_points
    if args.points:
        points = np.random.default_rng(7).choice(city.n_buildings, args.points, replace=False)
    delays = [int(x) for x in args.delays.split(",")]
    counts = [int(x) for x in args.brigades.split(",")]
    print(f"{scenario.name}: {len(points)} fire points, {args.cycles} cycles; buildings ever on fire (share escaped)")
    print(f"{'woken at':>9} " + " ".join(f"{f'{n} brigade' + ('s' if n > 1 else ''):>18}" for n in counts))
    for delay in delays:
        cells = []
        for n in counts:
            burnt = np.array([ladder_cell(scenario, city, int(b), delay, n, args.cycles) for b in points])
            cells.append(f"{burnt.mean():>9.1f} ({np.mean(burnt > args.escaped):>4.0%})")
        print(f"{delay:>9} " + " ".join(f"{c:>18}" for c in cells), flush=True)


if __name__ == "__main__":
    main()
