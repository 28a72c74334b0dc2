"""What each kind of agent costs a run, with everything it sets off: the run again with that
kind inert (placed, seen, buried and scored like the others, but its process sleeps from the
start), in one process per case, every case measured in this one run.

A profile splits a run's time by function; it cannot say what one kind of agent costs with its
knock-on work (the shouts of civilians that responders then hear, the messages of police that
everyone reads). "without it" is an upper bound of what any faster layer for that kind could
save: the kind's own work and the work it makes for others, at the price of a different run
(its score is printed, so the difference is visible). The second speed ratio (20,000 buildings ÷ default) reads off this
table: a 20,000-building run whose civilians cost next to nothing, divided by the default city
with every responder.

The last row of each city is another kind of probe: the same run (digest checked) whose route
questions are answered from a tape of it, so the time saved is exactly what its routing costs
(searches, kept trees, reading routes off them), the floor any faster router would reach.

    python bench/agent_shares.py [--cities default,20000] [--cycles 300] [--repeat 2]
"""

from __future__ import annotations

import argparse

from bench_engine import measure, vc_map_found

KINDS = {
    "civilians": ("rescue_des.agents.civilian", "Civilian"),
    "fire brigades": ("rescue_des.agents.fire_brigade", "FireBrigade"),
    "police": ("rescue_des.agents.police", "PoliceForce"),
    "ambulances": ("rescue_des.agents.ambulance", "AmbulanceTeam"),
}
FREE_ROUTING = "routing (taped)"  # the same run, every route read off a tape of it: what routing costs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cities", default="default,20000", help="comma-separated: default, vc2006, or a building count")
    ap.add_argument("--cycles", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=2, help="runs of each case (the best CPU time counts)")
    args = ap.parse_args()
    cities = [c if c in ("default", "vc2006") else int(c) for c in args.cities.split(",")]
    print(f"{'city':>8} {'inert':>16} {'run s':>7} {'cpu s':>7} {'score':>8} {'kind costs s':>12} {'share':>6}")
    cpu: dict[tuple[str, str], float] = {}  # (city, kind made inert or "") → best CPU s
    for city in cities:
        if city == "vc2006" and not vc_map_found():
            print("vc2006: skipped (its map folder vc-legacy is not on the map search path)")
            continue
        for kind, where in [("", None), *KINDS.items(), (FREE_ROUTING, None)]:
            m = measure(
                city,
                "all",
                args.cycles,
                args.repeat,
                "",
                inert=[where] if where else [],
                free_routing=kind == FREE_ROUTING,
            )
            cpu[(str(city), kind)] = m["cpu_s"]
            saved = cpu[(str(city), "")] - m["cpu_s"]
            costs = f"{saved:>12.2f} {saved / cpu[(str(city), '')]:>6.0%}" if kind else ""
            print(
                f"{city!s:>8} {kind or '(none)':>16} {m['run_s']:>7.2f} {m['cpu_s']:>7.2f} {m['score']:>8.2f} {costs}".rstrip(),
                flush=True,
            )
    if ("default", "") in cpu and ("20000", "") in cpu:
        default = cpu[("default", "")]
        print(
            f"\n20,000 buildings ÷ default, every responder (cpu): {cpu[('20000', '')] / default:.2f}; "
            f"with the 20,000-building city's civilians inert: {cpu[('20000', 'civilians')] / default:.2f}; "
            f"with both cities' routing taped: {cpu[('20000', FREE_ROUTING)] / cpu[('default', FREE_ROUTING)]:.2f}"
        )
    if ("default", "") in cpu:
        print(
            "default, every responder, routing taped ÷ nobody responding (cpu): "
            f"{cpu[('default', FREE_ROUTING)] / measure('default', 'none', args.cycles, args.repeat, '')['cpu_s']:.2f}"
        )


if __name__ == "__main__":
    main()
