"""Civilians who can only wait (buried, hurt, carried, locked) sleep between the turns that matter.

A buried or hurt civilian does something one cycle in ``SHOUT_EVERY`` (it calls for help), a
carried one nothing at all until it is set down, and a locked one only says again that it is
locked; waking each of them every cycle to find that out was a large part of a big city's run.
Instead each sleeps on an event of its own, and one process, once a cycle at the instant the
agents' turns begin, finds in numpy the sleepers whose turn has come or whose state changed
(dug out, healed, loaded, set down, dead) and wakes those, in index order; for a locked one
whose turn would change nothing else it says "locked" on its behalf. A woken civilian then does
what it always did: what it does depends only on the state it wakes to, which is the state it
would have seen waking every cycle (a change shows at the next cycle's turn either way). Only
the order of events within an instant differs.
"""

from __future__ import annotations

import numpy as np

ASLEEP_FOREVER = np.iinfo(np.int64).max
CARRIED, WAITING = 1, 2  # the states a civilian sleeps in (0: neither, it has to act)


class WaitingCivilians:
    def __init__(self, sim) -> None:
        self.sim = sim
        n = sim.humans.n
        self.wake_cycle = np.full(n, ASLEEP_FOREVER, np.int64)
        self.slept_in = np.zeros(n, np.int8)  # per human: the state it fell asleep in, 0 awake
        self._events: dict[int, object] = {}
        self._locked: dict[int, tuple] = {}  # human → (civilian, goal, road, belief version, event)

    def state(self) -> np.ndarray:
        """Per human: CARRIED, WAITING (``Civilian.live``'s test: buried, or hurt in a building
        that is not a refuge), or 0."""
        sim, h = self.sim, self.sim.humans
        carried = h.carried_by >= 0
        world = sim.world
        waiting = ~carried & ~world.in_refuge_all() & ((h.buried > 0) | ((h.building >= 0) & world.hurt_all()))
        out = np.zeros(h.n, np.int8)
        out[waiting] = WAITING
        out[carried] = CARRIED
        out[~sim.alive] = 0
        return out

    def sleep(self, human: int, state: int, until_cycle: int = ASLEEP_FOREVER):
        """An event that fires at the first cycle's turn from ``until_cycle`` on, or earlier when
        the human's state is no longer ``state``."""
        event = self.sim.env.event()
        self._events[human] = event
        self.slept_in[human] = state
        self.wake_cycle[human] = until_cycle
        return event

    def sleep_locked(self, civilian, goal: int, road: int):
        """An event for a civilian locked behind ``road`` on its way to ``goal``: each cycle's
        turn it says so again on its behalf (``Civilian.say_locked``) while its turn would
        change nothing else (``Civilian.stays_locked``), and fires at the first that would."""
        event = self.sim.env.event()
        self._locked[civilian.h] = (civilian, goal, road, civilian.belief.version, event)
        return event

    def wake_due(self) -> None:
        if not self._events and not self._locked:
            return
        sim = self.sim
        state = self.state()
        if self._events:
            asleep = self.slept_in > 0
            due = asleep & ((self.wake_cycle <= sim.cycle) | (state != self.slept_in))
            for h in np.flatnonzero(due).tolist():
                self.slept_in[h] = 0
                self.wake_cycle[h] = ASLEEP_FOREVER
                self._events.pop(h).succeed()
        if self._locked:
            alive = sim.alive
            for h, (civilian, goal, road, version, event) in list(self._locked.items()):
                if state[h] == 0 and alive[h] and civilian.stays_locked(goal, version):
                    civilian.say_locked(road)
                else:
                    del self._locked[h]
                    event.succeed()

    def run(self):
        """The process: at every cycle's turn of the agents (one second after its physics)."""
        sim = self.sim
        yield sim.env.timeout(sim.agents_start_time())
        while True:
            self.wake_due()
            yield sim.env.timeout(sim.until_next_cycle())
