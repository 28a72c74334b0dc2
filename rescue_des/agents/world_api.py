"""What an agent may read of its run: ``AgentView``, the one door from the agents to the simulation.

Agents hold a view, never the ``engine.Simulation``; ``agents.population.Population`` is the
view of a run. Decisions read an agent's belief; the view gives the time, the run's settings,
the fixed map with what is precomputed on it, and the world's state. Agents change the world
only through the methods of ``world.World`` (``view.world``): walk, clear, pour water, dig,
carry, enter and leave buildings. ``tests/test_agent_view.py`` checks that the agents read no
other name of it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np
    import simpy

    from rescue_des.agents.belief import Belief
    from rescue_des.agents.perception import Sight
    from rescue_des.agents.waiting import WaitingCivilians
    from rescue_des.city.model import City
    from rescue_des.city.prepared import PreparedCity
    from rescue_des.city.routing import RouteTrees
    from rescue_des.comms import Comms
    from rescue_des.events import Event
    from rescue_des.police.features import PathGeometry
    from rescue_des.rewards import RewardAccounting
    from rescue_des.scenario import Scenario
    from rescue_des.scripts import LiveParams
    from rescue_des.world import Humans, World


class AgentView(Protocol):
    # ---- time and events --------------------------------------------------------------------
    env: simpy.Environment  # for timeouts and events only: agents never run it
    dt: float

    @property
    def now(self) -> float: ...

    @property
    def cycle(self) -> int: ...

    def until_next_cycle(self) -> float:
        """Seconds to one second after the next cycle's physics (when agents act)."""
        ...

    def agents_start_time(self) -> float: ...

    def emit(self, event: Event) -> None: ...

    # ---- the run's settings and the map, with what is precomputed on it ----------------------
    scenario: Scenario
    live: LiveParams  # the settings a script may change during the run
    city: City
    prepared: PreparedCity
    sight: Sight
    route_trees: RouteTrees
    path_geometry: PathGeometry

    # ---- the world: read here, changed only through its methods ------------------------------
    world: World
    humans: Humans  # ``world.humans``
    alive: np.ndarray  # ``world.alive``

    # ---- the others: channels, civilians who wait, the police's rewards ----------------------
    comms: Comms
    n_agents: int  # the agents that share the radio budget
    waiting: WaitingCivilians
    rewards: RewardAccounting

    # ---- answers made for the agents ---------------------------------------------------------
    def belief_for(self, human: int) -> Belief:
        """A new agent's belief (its rows of the run's belief store)."""
        ...

    def agent_rng(self, human: int) -> np.random.Generator: ...

    def ideal_route(self, source: int, target: int) -> list[int] | None:
        """The shortest route ignoring every blockade (what a locked agent asks to open)."""
        ...

    def far_fires_seen_from(self, node: int) -> np.ndarray: ...

    def true_belief(self, heard: Belief) -> Belief:
        """The world's state now as a belief (what clairvoyant police decide on)."""
        ...

    def path_counts(self, belief: Belief) -> np.ndarray: ...

    def wake(self, human: int) -> None:
        """A civilian asleep in a refuge takes part again (an ambulance loaded it)."""
        ...
