"""Fire brigades: go to a known fire, pour water from within range, refill when empty.

Target choice (the scenario's ``[fire_brigades] target``): "nearest" known
burning building (the default, as the RCRS sample fire brigade), "least_fiery" (the earliest
stage first — fieryness 1 heating before 2 burning before 3 inferno — each later stage counting
``[fire_brigades] least_fiery_stage_m`` metres farther), or "dangerous" (the most total area,
weighted by nearness). Why "least_fiery" (ours): a young fire is the one a brigade can still
stop, and with "nearest" the brigades that the police's scouting tells of more fires are drawn
to near infernos and lose the young ones. The vc2006 scenarios use it; the generated default
city keeps "nearest" (docs/model.md, Fire brigades; the probes behind it:
docs/findings/calibration-probes.md, "The fire brigade's target").

A brigade stands at a node within ``water_range`` of the building (the building's entrance,
or the first such node on its route) and pours up to
``max_water_per_cycle`` each cycle through the fire model's API; it refills at a refuge or a
hydrant, whichever is nearer (a hydrant, slower to refill, counting a little farther:
``nearest_water``). The figures (pour rate 9000 per cycle, reach 40 m, tank 110000, refill
10000 at a refuge, 8000 at a hydrant) are those of RCRS's ``maps/gml/paris/config/resq-fire.cfg``
and live in :class:`rescue_des.hazards.fire.FireParams`. RCRS's configs differ here; the model
was calibrated with these (docs/findings/calibration-probes.md, "The fire brigade's figures").
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np

from rescue_des.agents.base import Agent
from rescue_des.hazards.fire import BURNING, BURNING_HEAVY
from rescue_des.world import FIRE_BRIGADE


class FireBrigade(Agent):
    kind = FIRE_BRIGADE

    def __init__(self, sim, human: int, index: int) -> None:
        super().__init__(sim, human, index)
        self.kit = sim.world.fire_params  # tank, pour rate, reach and refill rates: one place (FireParams)
        self.water = self.kit.tank_capacity
        self.target: int | None = None

    def has_work(self) -> bool:
        return len(self.belief.burning()) > 0 or self.water <= 0

    def choose_fire(self) -> int | None:
        fires = self.belief.burning()
        if len(fires) == 0:
            return None
        xy = self.sim.humans.xy_of(self.h, self.sim.now)
        d = np.linalg.norm(self.sim.city.building_xy[fires] - xy, axis=1)
        rule = self.sim.scenario.fire_brigades
        if rule.target == "dangerous":
            weight = self.sim.city.building_total_area[fires] / (1.0 + d / 100.0)
            return int(fires[int(np.argmax(weight))])
        if rule.target == "least_fiery":
            stage = self.belief.fieryness[fires].astype(float) - float(BURNING_HEAVY)  # 0 heating, 1 burning, 2 inferno
            return int(fires[int(np.argmin(d + rule.least_fiery_stage_m * stage))])
        return int(fires[int(np.argmin(d))])

    def in_range(self, building: int) -> bool:
        """Within ``water_range`` of the building's point, or at its entrance (which adjoins the
        building; some entrances lie farther than 50 m from the representative point)."""
        if self.node == int(self.sim.city.building_entrance[building]):
            return True
        xy = self.sim.city.node_xy[self.node]
        return float(np.linalg.norm(self.sim.city.building_xy[building] - xy)) <= self.kit.water_range

    def live(self) -> Generator:
        if self.water <= 0:
            yield from self.refill()
            return
        target = self.choose_fire()
        if target is None:
            yield from self.explore()
            return
        self.target = target
        if not self.in_range(target):
            goal = int(self.sim.city.building_entrance[target])
            result = yield from self.travel(
                goal, keep_going=lambda: not self.in_range(target) and self.belief.fieryness[target] in BURNING
            )
            if result == "locked" and not self.in_range(target):
                yield from self.be_locked(goal)
                return
        if self.in_range(target):
            yield from self.extinguish(target)

    def extinguish(self, building: int) -> Generator:
        sim, world = self.sim, self.sim.world
        while self.water > 0 and self.alive and world.burning_mask()[building]:
            amount = min(self.kit.max_water_per_cycle, self.water)
            used = world.pour_water(building, amount)
            self.water -= used
            self.act("extinguish", building, f"water={used:.0f}")
            yield self.next_cycle()
            self.perceive()
            self.belief.learn_fires(np.array([building]), world.fire_state.fieryness[[building]], sim.now)
            self.flush()

    def refill(self) -> Generator:
        sim = self.sim
        goal, rate = sim.world.nearest_water(self.node)
        if goal is None:
            yield from self.idle()
            return
        if self.node != goal:
            result = yield from self.travel(goal)
            if result == "locked":
                yield from self.be_locked(goal)
                return
        while self.water < self.kit.tank_capacity and self.alive:
            self.water = min(self.kit.tank_capacity, self.water + rate)
            self.act("refill", goal, f"water={self.water:.0f}")
            yield self.next_cycle()
