"""A synthetic event stream for a prepared city: drives the sinks without the engine.

Used by the recording tests and ``bench/bench_recording_sinks.py`` (``from tests.synthetic
import ...``, the checkout's root on the path), and handy to look at the viewer layout. The physics is fake but the shapes and the order are the engine's: per cycle,
actions, messages, road clearing, decisions and coefficient updates, then ``CycleState`` and
``ScoreSample``; fires grow 1→3 and burn out (8) or are put out (4..7); blockades shrink as the
police clear them. Same city and seed give the same stream.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from rescue_des import events as ev
from rescue_des.city.prepared import PreparedCity
from rescue_des.hazards.fire import BURNING_HEAVY, BURNING_LITTLE, BURNT_OUT, UNBURNT, WATER_DAMAGE
from rescue_des.police.features import FEATURE_NAMES
from rescue_des.world import CIVILIAN, KIND_NAMES, POLICE_FORCE, Kind

HP_FULL = 10_000


def human_kinds(prepared: PreparedCity) -> np.ndarray:
    pop = prepared.city.population
    sizes = (len(pop.civilians), len(pop.fire_brigades), len(pop.police_forces), len(pop.ambulance_teams))
    return np.concatenate([np.full(n, k, np.int8) for k, n in zip(Kind, sizes, strict=True)])


def synthetic_meta(name: str = "synthetic", seed: int = 0, cycles: int = 20, cycle_seconds: float = 60.0) -> dict:
    import rescue_des

    return {
        "name": name,
        "seed": seed,
        "version": rescue_des.__version__,
        "cycles": cycles,
        "cycle_seconds": cycle_seconds,
        "scenario": {"name": name, "run": {"seed": seed, "cycles": cycles, "cycle_seconds": cycle_seconds}},
    }


def synthetic_events(
    prepared: PreparedCity, cycles: int = 20, seed: int = 0, dt: float = 60.0, decide_every: int = 4
) -> Iterator[ev.Event]:
    city = prepared.city
    rng = np.random.default_rng(seed)
    kind = human_kinds(prepared)
    n_b, n_r, n_h = city.n_buildings, city.n_roads, len(kind)
    police = np.flatnonzero(kind == POLICE_FORCE)
    pop = city.population
    nodes = np.concatenate(
        [city.building_entrance[pop.civilians], pop.fire_brigades, pop.police_forces, pop.ambulance_teams]
    )
    nodes = nodes.astype(np.int64)
    xy = np.where(
        (kind == CIVILIAN)[:, None],
        city.building_xy[np.concatenate([pop.civilians, np.zeros(n_h - len(pop.civilians), np.int64)]).astype(int)],
        city.node_xy[nodes],
    ).astype(float)
    goal = xy.copy()
    hp = np.full(n_h, HP_FULL, np.int64)
    buried = np.zeros(n_h)
    fier = np.zeros(n_b, np.int8)
    burn_age = np.zeros(n_b, np.int64)
    temp = np.full(n_b, 20.0, np.float32)
    block = np.zeros(n_r)
    alpha = np.full((len(police), len(FEATURE_NAMES)), 1.0)
    paths = prepared.paths
    special = city.special_buildings()
    dist = np.linalg.norm(city.building_xy[:, None] - city.building_xy[None], axis=2) if n_b <= 2000 else None

    for c in range(cycles):
        t = c * dt
        if c == 1:
            block = np.where(rng.random(n_r) < 0.35, city.road_width * rng.uniform(0.3, 1.0, n_r), 0.0)
            civilians = kind == CIVILIAN
            buried[civilians] = np.where(rng.random(int(civilians.sum())) < 0.3, rng.integers(10, 60), 0)
            yield ev.Earthquake(
                t,
                c,
                intensity=1.0,
                damaged_buildings=int(n_b * 0.4),
                blocked_roads=int((block > 0).sum()),
                buried_humans=int((buried > 0).sum()),
                brokenness=np.round(rng.uniform(0, 1, n_b), 3),
            )
            start = pop.fire_points if len(pop.fire_points) else rng.choice(n_b, 1)
            fier[start] = BURNING_HEAVY
            yield ev.Ignition(t, c, buildings=tuple(int(b) for b in start), cause="fire_point")
        if c == cycles // 2 and c > 1:
            extra = rng.random(n_r) < 0.05
            block = np.where(extra, np.maximum(block, city.road_width * 0.8), block)
            yield ev.Aftershock(
                t, c, intensity=0.6, damaged_buildings=int(n_b * 0.05), new_blocked_roads=int(extra.sum())
            )
            yield ev.ScriptFired(
                t, c, action="aftershock", detail={"intensity": 0.6, "newly_impassable": int(extra.sum())}
            )

        # fire: burning buildings age, heat their neighbours, some are put out, others burn out
        burning = (fier >= BURNING_HEAVY) & (fier <= BURNING_LITTLE)
        burn_age[burning] += 1
        fier[burning & (burn_age > 2)] = np.minimum(fier[burning & (burn_age > 2)] + 1, BURNING_LITTLE)
        fier[burning & (burn_age > 10)] = BURNT_OUT
        out = burning & (rng.random(n_b) < 0.03)
        fier[out] = WATER_DAMAGE + np.minimum(burn_age[out] // 3, 3).astype(np.int8)  # wet, or put out
        if dist is not None and burning.any():
            near = (dist[burning] < 45).any(axis=0) & (fier == UNBURNT) & ~special
            new = np.flatnonzero(near & (rng.random(n_b) < 0.15))
            if len(new):
                fier[new] = BURNING_HEAVY
                yield ev.Ignition(t, c, buildings=tuple(int(b) for b in new), cause="random")
        temp = np.where(
            (fier >= BURNING_HEAVY) & (fier <= BURNING_LITTLE), 300.0 + 200.0 * fier, np.maximum(temp * 0.9, 20.0)
        ).astype(np.float32)

        # agents move toward a node; police clear roads and decide
        moving = kind != CIVILIAN
        arrive = moving & (np.linalg.norm(goal - xy, axis=1) < 1.0)
        goal[arrive] = city.node_xy[rng.integers(0, city.n_nodes, int(arrive.sum()))]
        step = goal - xy
        d = np.maximum(np.linalg.norm(step, axis=1, keepdims=True), 1e-9)
        xy = xy + np.where(moving[:, None], step / d * np.minimum(d, 60.0), 0.0)
        for i, h in enumerate(police):
            if (c + i) % decide_every == 0:
                cand = rng.choice(paths.n_paths, size=min(5, paths.n_paths), replace=False)
                feats = np.round(rng.uniform(0, 10, (len(cand), len(FEATURE_NAMES))), 4)
                vals = np.round(feats @ alpha[i], 4)
                order = np.argsort(-vals, kind="stable")
                yield ev.Decision(
                    t,
                    c,
                    agent=int(h),
                    police_index=i,
                    chosen_path=int(cand[order[0]]),
                    value=float(vals[order[0]]),
                    alpha=tuple(float(a) for a in alpha[i]),
                    candidates=tuple(int(cand[k]) for k in order),
                    features=tuple(tuple(float(x) for x in feats[k]) for k in order),
                    values=tuple(float(vals[k]) for k in order),
                    reason="known_blocked",
                )
                road = int(rng.choice(paths.members(int(cand[order[0]]))))
                if block[road] > 0:
                    cleared = min(block[road], 1.5)
                    block[road] -= cleared
                    yield ev.RoadCleared(
                        t,
                        c,
                        agent=int(h),
                        road=road,
                        cleared_m2=float(cleared * 10),
                        remaining_m2=float(block[road] * 10),
                    )
                yield ev.AgentAction(t, c, agent=int(h), action="move", target=road)
            if c % 7 == 6:
                before = tuple(float(a) for a in alpha[i])
                alpha[i] = np.round(np.clip(alpha[i] + rng.normal(0, 0.2, len(FEATURE_NAMES)), 0, None), 6)
                yield ev.CoefficientUpdate(
                    t,
                    c,
                    agent=int(h),
                    police_index=i,
                    method="prl",
                    alpha_before=before,
                    alpha_after=tuple(float(a) for a in alpha[i]),
                    signals={"reward": float(np.round(rng.normal(), 4)), "cleared": 1.0},
                )
        block = np.maximum(block - rng.uniform(0, 0.1, n_r) * (block > 0), 0.0)
        block[block < 0.2] = 0.0
        for s in rng.choice(np.flatnonzero(moving), size=min(3, int(moving.sum())), replace=False):
            yield ev.Message(
                t,
                c,
                sender=int(s),
                receiver=-1,
                channel="radio",
                topic="report",
                size=40,
                sent=t,
                status="delivered",
                receivers=5,
            )

        # injuries
        alive = hp > 0
        hurt = alive & (buried > 0)
        hp[hurt] = np.maximum(hp[hurt] - rng.integers(50, 400, int(hurt.sum())), 0)
        for h in np.flatnonzero(alive & (hp <= 0)):
            yield ev.HumanDied(t, c, human=int(h), kind_of_human=KIND_NAMES[kind[h]], cause="buried")

        yield ev.CycleState(
            t,
            c,
            fieryness=fier.copy(),
            temperature=temp.copy(),
            block_width=block.copy(),
            human_xy=xy.copy(),
            human_hp=hp.astype(np.int32),
            human_buried=buried.copy(),
        )
        civ = kind == CIVILIAN
        yield ev.ScoreSample(
            t,
            c,
            score=float(np.count_nonzero(hp[civ] > 0) + hp[civ].sum() / HP_FULL / max(civ.sum(), 1)),
            score_rsl21=float(hp[civ].sum() / HP_FULL),
            humans_alive=int(np.count_nonzero(hp > 0)),
            civilians_alive=int(np.count_nonzero(hp[civ] > 0)),
            hp_ratio=float(hp.sum() / (HP_FULL * n_h)) if n_h else 1.0,
            building_ratio=float(np.mean((fier == UNBURNT) | (fier == WATER_DAMAGE))) if n_b else 1.0,
            burning_buildings=int(np.count_nonzero((fier >= BURNING_HEAVY) & (fier <= BURNING_LITTLE))),
            burnt_buildings=int(np.count_nonzero(fier == BURNT_OUT)),
            blocked_roads=int(np.count_nonzero(city.road_width - block < 2.0)),
        )
