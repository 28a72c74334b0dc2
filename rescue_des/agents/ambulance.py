"""Ambulance teams: find buried or hurt people (belief), unbury, load, carry to a refuge, unload.

Choice: the nearest known buried living person, preferring those nobody else is rescuing;
a person buried deeper than ``TEAM_UP_BURIEDNESS`` welcomes a second and third team. A team
says it is rescuing when it sets off and again every ``RESCUING_EVERY`` cycles on its way and
while it digs (others count a team as busy for ten cycles after they last heard it; a trip
often takes longer); a locked team says nothing, so others may go. Each team lowers
buriedness by 1 per cycle (docs/model.md, Ambulance teams). The team loads the person in the turn it frees them (else
the freed civilian walks off first) and says so, as a "buried" report of 0 (the person needs no
ambulance), so that other teams stop coming; a team that finds its victim gone (loaded by
another, walked off, dead) forgets them. Loading and unloading take a cycle each.
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np

from rescue_des.agents.base import Agent
from rescue_des.comms import Item
from rescue_des.world import AMBULANCE_TEAM, CIVILIAN

TEAM_UP_BURIEDNESS = 30.0
MAX_TEAM = 3
BUSY_PENALTY_M = 400.0
RESCUING_EVERY = 5  # cycles between a digging team's "rescuing" reports (half the 10 others count)


class AmbulanceTeam(Agent):
    kind = AMBULANCE_TEAM
    _claim: tuple[int, int] | None = None  # (victim, cycle) of its last "rescuing"

    def claim(self, victim: int) -> None:
        """Say "rescuing" for ``victim``, unless said for it within ``RESCUING_EVERY`` cycles."""
        cycle = self.sim.cycle
        if self._claim is not None and self._claim[0] == victim and cycle - self._claim[1] < RESCUING_EVERY:
            return
        self._claim = (victim, cycle)
        self.tell(Item("rescuing", victim, 0.0, self.h, seen=self.sim.now))

    def still_wanted(self, victim: int) -> bool:
        """On its way (after each road): the victim still needs it; it says so again when due."""
        if victim not in self.belief.buried:
            return False
        self.claim(victim)
        return True

    def has_work(self) -> bool:
        return bool(self.belief.buried)

    def choose_victim(self) -> int | None:
        b = self.belief
        victims = [h for h in b.buried if h not in b.dead]
        if not victims:
            return None
        xy = self.sim.humans.xy_of(self.h, self.sim.now)
        team: dict[int, int] = {}
        horizon = self.sim.now - 10 * self.sim.dt
        for amb, (h, t) in b.rescuing.items():
            if amb != self.h and t >= horizon:
                team[h] = team.get(h, 0) + 1
        best, best_cost = None, np.inf
        for h in victims:
            building, buriedness, _ = b.buried[h]
            d = float(np.linalg.norm(self.sim.city.building_xy[building] - xy))
            helpers = team.get(h, 0)
            wanted = 1 + (MAX_TEAM - 1) * (buriedness > TEAM_UP_BURIEDNESS)
            cost = d + (BUSY_PENALTY_M * 5 if helpers >= wanted else BUSY_PENALTY_M * helpers)
            if cost < best_cost:
                best, best_cost = h, cost
        return best

    def live(self) -> Generator:
        victim = self.choose_victim()
        if victim is None:
            yield from self.explore()
            return
        building = self.belief.buried[victim][0]
        if self.locked_road is None:  # a locked team cannot come: it leaves the victim to others
            self.claim(victim)
        goal = int(self.sim.city.building_entrance[building])
        result = yield from self.travel(goal, keep_going=lambda: self.still_wanted(victim))
        if result == "locked":
            yield from self.be_locked(goal)
            return
        if result != "arrived":
            return
        yield from self.rescue(victim, building)

    def rescue(self, victim: int, building: int) -> Generator:
        sim, world = self.sim, self.sim.world
        while self.alive and sim.alive[victim] and sim.humans.buried[victim] > 0:
            self.claim(victim)
            world.unbury(victim, 1.0)
            self.act("rescue", victim, f"buriedness={sim.humans.buried[victim]:.0f}")
            if sim.humans.buried[victim] <= 0:
                break  # load at once: a freed civilian would get up and walk off in this very cycle
            yield self.next_cycle()
            self.perceive()
            self.flush()
        if not self.alive:
            return
        self.belief.forget_victim(victim, sim.now)  # freed by this team, dead, or taken by another
        if not sim.alive[victim] or sim.humans.building[victim] != building or victim in world.carried_by_any():
            return
        if sim.humans.kind[victim] != CIVILIAN:
            return  # a freed agent goes back to work by itself (RCRS loads civilians only)
        world.load(self.h, victim)
        sim.wake(victim)  # a civilian asleep in a refuge takes part again
        self.act("load", victim)
        self.tell(Item("buried", victim, 0.0, building, seen=sim.now))  # no team need come now
        yield self.next_cycle()
        refuge_node = world.nearest_refuge_node(self.node)
        if refuge_node is not None and refuge_node != self.node:
            result = yield from self.travel(refuge_node)
            while result == "locked" and self.alive:
                yield from self.be_locked(refuge_node)
                result = yield from self.travel(refuge_node)
        if self.alive:
            refuge = world.refuge_at(self.node)
            world.unload(self.h, refuge)
            self.act("unload", victim, f"refuge={refuge}")
            yield self.next_cycle()
