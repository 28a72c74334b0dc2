"""Civilians who can only wait sleep between their turns (``agents.waiting``), yet act on the
same cycles as when they woke every cycle: they call for help on their own cycles, say they
are locked every cycle, and act at the first cycle's turn after their state changes."""

from __future__ import annotations

from rescue_des.agents.civilian import DOUBT_AFTER_CYCLES, SHOUT_EVERY
from rescue_des.engine import Simulation
from tests.test_agents import calm, spy_voice, tiny


def test_a_buried_civilian_calls_on_its_own_cycles_and_gets_up_the_cycle_it_is_freed() -> None:
    prepared = tiny(civilians=[0, 0, 0])  # three in one building: each its own shouting phase
    sim = Simulation(calm(), seed=1, cycles=60, prepared=prepared, police="none")
    sim.env.run(until=1.5 * sim.dt)  # after the earthquake (intensity 0: nobody buried)
    sim.humans.buried[:3] = 40.0
    said = spy_voice(sim)
    sim.env.run(until=20.5 * sim.dt)
    start = sim.scenario.run.agents_start_cycle
    for k, h in enumerate(range(3)):
        cycles = [c for c, who, topic in said if who == h and topic == "buried"]
        assert cycles == [c for c in range(start, 21) if c % SHOUT_EVERY == k % SHOUT_EVERY], h
    home = int(sim.humans.building[1])
    sim.humans.buried[1] = 0.0  # dug out, unhurt: it must get up at the next cycle's turn, not its next call
    sim.env.run(until=21 * sim.dt + 1.5)
    assert sim.humans.building[1] != home
    assert sim.humans.building[0] == home and sim.humans.building[2] == home


def test_a_locked_civilian_says_so_every_cycle_and_walks_on_once_it_tries_the_opened_road() -> None:
    prepared = tiny(civilians=[0], blocked=(0, 1))  # both roads out of node 0
    sim = Simulation(calm(), seed=1, cycles=60, prepared=prepared, police="none")
    said = spy_voice(sim)
    sim.env.run(until=15.5 * sim.dt)
    locked = [c for c, _, topic in said if topic == "locked"]
    assert locked and locked == list(range(locked[0], 16))  # once every cycle, none skipped
    sim.world.roads.clear(0, 1e9)
    sim.world.roads.clear(1, 1e9)
    sim.world.roads_changed()
    sim.env.run(until=40.5 * sim.dt)
    # it doubts the blockade it saw last (cycle 15 at the latest) five cycles on, finds the road
    # open and walks it, saying "unlocked" once it is across (a civilian walks 12 m a minute)
    assert [c for c, _, topic in said if topic == "locked"][-1] <= 15 + DOUBT_AFTER_CYCLES + 1
    assert [topic for _, _, topic in said][-1] == "unlocked"


def test_a_locked_civilian_that_hears_of_a_new_blockade_takes_its_turn_again() -> None:
    """News that changes its belief wakes it (its next turn is planned on the new belief)."""
    prepared = tiny(civilians=[0], blocked=(0, 1))
    sim = Simulation(calm(), seed=1, cycles=60, prepared=prepared, police="none")
    sim.env.run(until=8.5 * sim.dt)
    civilian = sim.population.by_human[0]
    assert 0 in sim.population.waiting._locked
    other = next(r for r in range(prepared.city.n_roads) if civilian.belief.passable[r] != 0)
    civilian.belief.learn_road(other, False, sim.now)
    sim.env.run(until=9 * sim.dt + 1.5)
    _, _, _, version, _ = sim.population.waiting._locked[0]
    assert version == civilian.belief.version  # it slept again, on the belief it woke to
