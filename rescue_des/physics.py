"""The periodic physics of a run: the earthquake (cycle 1), fire and damage, one SimPy process each.

Each process applies a hazard model (``hazards/``: pure functions of arrays) to the world and
emits what happened. At a cycle's start they run in the order ``engine.Simulation`` starts
them — earthquake, fire, damage, then the score sampler — because SimPy resumes processes
waiting on equal times in the order they were scheduled.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from rescue_des import events as ev
from rescue_des.hazards import collapse, fire, injury
from rescue_des.world import CIVILIAN, FIRE_BRIGADE, KIND_NAMES, World


class Physics:
    def __init__(self, scenario, live, world: World, rng: dict, emit: Callable[[ev.Event], None]) -> None:
        self.scenario, self.live, self.world, self.rng, self.emit = scenario, live, world, rng, emit
        self.clock = world.clock
        self.blocked_start = 0  # roads the earthquake left impassable

    def earthquake(self):
        clock, world, city = self.clock, self.world, self.world.city
        yield clock.env.timeout(1 * clock.dt)
        intensity = self.scenario.disaster.intensity
        rng = self.rng["earthquake"]
        damage_class, world.brokenness = collapse.draw_damage(city.building_material, intensity, rng)
        if city.initial_block_width is not None and self.scenario.map.use_map_blockades:
            blocks = (city.initial_block_width,)
        else:
            blocks = self.collapse_blockades(world.brokenness, rng)
        if self.scenario.disaster.debris:
            world.roads.set_blocks(*blocks)
        world.roads_changed()
        self.blocked_start = int(np.count_nonzero(~world.roads.passable()))
        humans = world.humans
        inside = humans.building >= 0
        idx = np.flatnonzero(inside)
        b = humans.building[idx]
        mat, brk = city.building_material[b], world.brokenness[b]
        buried = collapse.buriedness(mat, brk, rng).astype(float)
        buried[world.refuge_mask[b]] = 0.0
        humans.buried[idx] = buried
        is_agent = humans.kind[idx] != CIVILIAN
        d0 = collapse.initial_injury(mat, brk, is_agent, rng)
        d0[world.refuge_mask[b]] = 0.0
        bury0 = np.where(buried > 0, collapse.bury_injury(is_agent, rng), 0.0)
        collapse_damage, bury_damage = world.damage.collapse.copy(), world.damage.bury.copy()
        collapse_damage[idx] += d0
        bury_damage[idx] += bury0
        world.damage = replace(world.damage, collapse=collapse_damage, bury=bury_damage)
        self.emit(
            ev.Earthquake(
                clock.now,
                clock.cycle,
                intensity=intensity,
                damaged_buildings=int(np.count_nonzero(damage_class > 0)),
                blocked_roads=self.blocked_start,
                buried_humans=int(np.count_nonzero(humans.buried > 0)),
                brokenness=world.brokenness.copy(),
            )
        )

    def collapse_blockades(self, brokenness: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        city = self.world.city
        return collapse.blockades_with_length(
            city.road_head,
            city.road_tail,
            city.road_width,
            city.node_xy,
            city.building_xy,
            city.building_entrance,
            city.building_floors,
            brokenness,
            rng,
            facing=np.sqrt(city.building_ground_area),
            road_length=city.road_length,
        )

    def fire(self):
        clock, world = self.clock, self.world
        yield clock.env.timeout(1 * clock.dt)
        points = world.city.population.fire_points
        if len(points):
            self.ignite(points, "fire_point")
        # RCRS RandomIgnitionModel: a Poisson number of ignitions per cycle, each the next still
        # unburnt building of one random order drawn at the start; so runs of a seed that differ
        # only in what the responders did meet the same ignitions at the same times.
        rng = self.rng["ignitions"]
        order = iter(rng.permutation(world.city.n_buildings).tolist())
        while True:
            k = int(rng.poisson(float(self.live["disaster.random_ignition_rate"])))
            chosen: list[int] = []
            while len(chosen) < k and (b := next(order, None)) is not None:
                if world.fire_state.fieryness[b] == fire.UNBURNT and not world.non_flammable[b]:
                    chosen.append(b)
            if chosen:
                self.ignite(np.asarray(chosen), "random")
            world.fire_state = fire.step(
                world.fire_state, world.fire_weights, world.wall_area, world.fire_params, self.rng["fire"]
            )
            world.note_ignitions()
            yield clock.env.timeout(clock.dt)

    def ignite(self, buildings: np.ndarray, cause: str) -> None:
        world = self.world
        buildings = np.asarray(buildings, dtype=np.int64)
        buildings = fire.ignitable(world.fire_state, buildings[~world.non_flammable[buildings]])
        if len(buildings) == 0:
            return
        world.fire_state = fire.ignite(world.fire_state, buildings, world.fire_params)
        world.note_ignitions()
        self.emit(
            ev.Ignition(self.clock.now, self.clock.cycle, buildings=tuple(int(b) for b in buildings), cause=cause)
        )

    def damage(self):
        clock, world = self.clock, self.world
        yield clock.env.timeout(1 * clock.dt)
        while True:
            h = world.humans
            inside = h.building >= 0
            in_refuge = inside & world.refuge_mask[np.maximum(h.building, 0)]
            burning = world.burning_mask()
            in_burning = inside & burning[np.maximum(h.building, 0)]
            rng = self.rng["injury"]
            burns = collapse.fire_injury(h.kind != CIVILIAN, h.kind == FIRE_BRIGADE, rng)
            world.damage = injury.step_damage(
                world.damage, in_refuge, np.where(in_burning, burns, 0.0), rng, injury.InjuryParams()
            )
            died = world.alive & (world.damage.hp <= 0)
            for k in np.flatnonzero(died):
                cause = "fire" if in_burning[k] else ("buried" if h.buried[k] > 0 else "injury")
                self.emit(
                    ev.HumanDied(clock.now, clock.cycle, human=int(k), kind_of_human=KIND_NAMES[h.kind[k]], cause=cause)
                )
            if died.any():
                world.record_deaths(died)
            yield clock.env.timeout(clock.dt)
