"""Civilians: those free to move walk toward the nearest refuge; buried or hurt ones wait and call for help.

A civilian sees like an agent but has no radio: it shouts (voice) when it is buried, hurt or
locked (and once more when it walks again: "unlocked"), which is how agents within earshot
learn of it. It routes on what it saw itself and what it heard said around it.
A hurt civilian (any damage rate above 0) does not walk, as in *RCRS* (traffic3 moves no
civilian with damage > 0, and the sample civilian only walks when unhurt): it waits in its
building for an ambulance to carry it to a refuge.
"""

from __future__ import annotations

from collections.abc import Generator

from rescue_des.agents.base import Agent
from rescue_des.agents.waiting import CARRIED, WAITING
from rescue_des.comms import Item, Packet
from rescue_des.world import CIVILIAN

SHOUT_EVERY = 3  # cycles between two calls for help of a buried civilian
DOUBT_AFTER_CYCLES = 5  # a locked civilian tries again a blockade it saw this many cycles ago


class Civilian(Agent):
    kind = CIVILIAN
    speed_key = "civilian_m_per_min"  # RCRS traffic3: 0.2 m/s
    uses_radio = False

    def perceive(self, force: bool = False) -> None:
        """Civilians report nothing; they learn a blockade when they reach it (``travel``)."""

    def hear_rest(self, packet: Packet) -> None:
        """Of what is heard beyond road states and fires, a civilian keeps only the roads that
        locked agents say they are stuck behind: it routes on its belief, and never rescues,
        clears or counts who is locked (the victims and requests others keep are no use to it)."""
        b = self.belief
        for road, seen in packet.roads_named_blocked():
            b.learn_road(road, False, seen)

    def rest(self) -> Generator:
        """Safe in a refuge, a civilian has nothing left to do: instead of waking every cycle to
        find that out, it sleeps until an ambulance loads it (which never happens in practice)
        and hears nothing meanwhile (what it would learn it could not act on)."""
        self.resting = self.sim.env.event()
        yield self.resting
        self.resting = None

    def live(self) -> Generator:
        sim, world = self.sim, self.sim.world
        h = self.h
        if sim.humans.carried_by[h] >= 0:  # nothing to do until it is set down
            yield sim.waiting.sleep(h, CARRIED)
            return
        if world.in_refuge(h):
            yield from self.rest()
            return
        buried, hurt = sim.humans.buried[h] > 0, world.waits_for_ambulance(h)
        if buried or hurt:  # trapped, or too hurt to walk: call for help and wait
            cycle, phase = sim.cycle, self.index % SHOUT_EVERY
            if cycle % SHOUT_EVERY == phase:
                topic = "buried" if buried else "injured"
                self.outbox = [Item(topic, h, float(sim.humans.buried[h]), int(sim.humans.building[h]), seen=sim.now)]
                self.flush()
            next_shout = cycle + 1 + (phase - cycle - 1) % SHOUT_EVERY
            yield sim.waiting.sleep(h, WAITING, next_shout)  # or sooner, when it is freed, healed, loaded or dies
            return
        if sim.humans.building[h] >= 0:
            world.leave_building(h)
        goal = world.nearest_refuge_node(self.node)
        if goal is None:
            yield self.next_cycle()
            return
        if self.node == goal:
            world.enter_refuge(h, world.refuge_at(goal))
            yield self.next_cycle()
            return
        result = yield from self.travel(goal)
        if result == "locked":
            road = self.first_blocked_on_ideal_route(goal)
            if road is None:
                yield self.next_cycle()
            else:
                self.locked_road = road  # ``travel`` says "unlocked" when it walks on
                self.say_locked(road)
                # it says so again every cycle while nothing changes, woken when something does
                yield sim.waiting.sleep_locked(self, goal, road)
            self.forget_old_blocks(horizon_cycles=DOUBT_AFTER_CYCLES)

    def say_locked(self, road: int) -> None:
        self.outbox = [Item("locked", road, float(self.kind), self.h, seen=self.sim.now)]
        self.flush()

    def stays_locked(self, goal: int, version: int) -> bool:
        """Whether this cycle's turn of a civilian locked on its way to ``goal`` would end where
        the last one did, saying it is locked: its belief is as it was then (``version``), none of
        the blockades it knows is old enough for ``forget_old_blocks`` to doubt it, and ``goal``
        is still its nearest refuge with a bed."""
        sim, b = self.sim, self.belief
        known_at, oldest = self._oldest_block
        return (
            b.version == version
            and known_at == version
            and oldest >= sim.now - DOUBT_AFTER_CYCLES * sim.dt
            and sim.world.nearest_refuge_node(self.node) == goal
        )
