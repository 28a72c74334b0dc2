"""Civilians: those free to move walk toward the nearest refuge; buried ones wait and call for help.

A civilian sees like an agent but has no radio: it shouts (voice) when it is buried or
locked, which is how agents within earshot learn of it. It routes on what it saw itself.
"""

from __future__ import annotations

from collections.abc import Generator

from rescue_des.agents.base import CIVILIAN_SPEED, Agent
from rescue_des.comms import Item
from rescue_des.world import CIVILIAN

SHOUT_EVERY = 3  # cycles between two calls for help of a buried civilian


class Civilian(Agent):
    kind = CIVILIAN
    speed = CIVILIAN_SPEED
    uses_radio = False

    def perceive(self, force: bool = False) -> None:
        """Civilians report nothing; they learn a blockade when they reach it (``travel``)."""

    def live(self) -> Generator:
        sim = self.sim
        h = self.h
        if sim.humans.carried_by[h] >= 0 or sim.in_refuge(h):
            yield self.next_cycle()
            return
        if sim.humans.buried[h] > 0:
            if sim.cycle % SHOUT_EVERY == self.index % SHOUT_EVERY:
                self.outbox = [
                    Item("buried", h, float(sim.humans.buried[h]), int(sim.humans.building[h]), seen=sim.now)
                ]
                self.flush()
            yield self.next_cycle()
            return
        if sim.humans.building[h] >= 0:
            sim.leave_building(h)
        goal = sim.nearest_refuge_node(self.node)
        if goal is None:
            yield self.next_cycle()
            return
        if self.node == goal:
            sim.enter_refuge(h, sim.refuge_at(goal))
            yield self.next_cycle()
            return
        result = yield from self.travel(goal)
        if result == "locked":
            road = self.first_blocked_on_ideal_route(goal)
            if road is not None:
                self.outbox = [Item("locked", road, float(self.kind), h, seen=sim.now)]
                self.flush()
            yield self.next_cycle()
            self.forget_old_blocks(horizon_cycles=5)
