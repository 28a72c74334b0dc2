"""The responders and civilians of a run, and the view of the run they share (``AgentView``).

One SimPy process per agent, civilians included. What the agents share but never change is
built here once: what is visible from each node, the routing trees, the path geometry for
police features, the belief store whose rows are their beliefs.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rescue_des.agents.ambulance import AmbulanceTeam
from rescue_des.agents.belief import Belief, BeliefStore
from rescue_des.agents.civilian import Civilian
from rescue_des.agents.fire_brigade import FireBrigade
from rescue_des.agents.perception import FarFires, build_sight
from rescue_des.agents.police import PoliceForce
from rescue_des.agents.waiting import WaitingCivilians
from rescue_des.city.routing import RouteTrees, all_ideal_trees
from rescue_des.police import features as feat
from rescue_des.police.learners import make_learner
from rescue_des.world import AMBULANCE_TEAM, CIVILIAN, FIRE_BRIGADE, POLICE_FORCE


class IdlePolice(PoliceForce):
    """``--police none``: police that stand still (they still see and report)."""

    def live(self):
        yield from self.idle()


class Population:
    """The agents of one run; to them, the run itself (``agents.world_api.AgentView``)."""

    def __init__(
        self,
        *,
        env,
        scenario,
        live,
        prepared,
        world,
        comms,
        rewards,
        emit: Callable,
        seed: int,
        police_mode: str,
        coefficients: dict | None,
    ) -> None:
        self.env, self.scenario, self.live, self.prepared = env, scenario, live, prepared
        self.world, self.comms, self.rewards, self.emit, self.seed = world, comms, rewards, emit, seed
        self.dt = scenario.run.cycle_seconds
        city = self.city = prepared.city
        self.humans, self.alive = world.humans, world.alive
        range_m = scenario.perception.range_m
        self.sight = prepared.memo(("sight", range_m), lambda: build_sight(city, range_m))
        self.full_matrix = prepared.memo(("full_matrix",), lambda: prepared.graph.matrix(None))
        graph = prepared.graph
        ideal_pred = prepared.memo(("ideal_trees",), lambda: all_ideal_trees(graph, self.full_matrix))
        # the refuges' distances from every node (what civilians walk toward) direct big maps' searches
        goals = {int(n): world.refuge_node_distance[i] for i, n in enumerate(world.refuge_nodes)}
        self.route_trees = RouteTrees(graph, ideal_pred=ideal_pred, goal_distances=goals)
        self.path_geometry = prepared.memo(("path_geometry",), lambda: feat.path_geometry(prepared))
        kinds = self.humans.kind
        # human h's belief is row h of one store; only responders keep fire rows
        responders = np.flatnonzero(kinds != CIVILIAN)
        self.belief_store = BeliefStore(city.n_roads, city.n_buildings, len(kinds), len(responders))
        self._fire_rows = {int(h): k for k, h in enumerate(responders)}
        self._far_fires: FarFires | None = None  # made when an agent first looks
        self.n_agents = len(responders)
        self.waiting = WaitingCivilians(self)
        self.agents = self._responders(police_mode, coefficients or {})
        self.civilians = [Civilian(self, h, i) for i, h in enumerate(np.flatnonzero(kinds == CIVILIAN))]
        self.by_human = {a.h: a for a in self.agents + self.civilians}
        self.police = [a for a in self.agents if isinstance(a, PoliceForce)]

    def _responders(self, police_mode: str, store: dict) -> list:
        kinds = self.humans.kind
        agents: list = [FireBrigade(self, h, i) for i, h in enumerate(np.flatnonzero(kinds == FIRE_BRIGADE))]
        for i, h in enumerate(np.flatnonzero(kinds == POLICE_FORCE)):
            partition = int(self.prepared.police_partition[i])
            if police_mode == "none":
                agents.append(IdlePolice(self, h, i, partition, make_learner("uniform", self.scenario, None)))
            else:
                # a police's own entry, else the store's α for every police (fixed α rows)
                stored = store.get("police", {}).get(str(i)) or (
                    {"alpha": store["alpha"]} if "alpha" in store else None
                )
                agents.append(PoliceForce(self, h, i, partition, make_learner(police_mode, self.scenario, stored)))
        agents += [AmbulanceTeam(self, h, i) for i, h in enumerate(np.flatnonzero(kinds == AMBULANCE_TEAM))]
        return agents

    def start(self) -> None:
        """One process per agent, then the one that wakes the waiting civilians."""
        for a in self.agents + self.civilians:
            self.env.process(a.run())
        self.env.process(self.waiting.run())

    # ---- what the comms need of the agents -------------------------------------------------
    def listening(self) -> np.ndarray:
        """The living agents (who hear the radio)."""
        alive = self.alive
        return np.fromiter((a.h for a in self.agents if alive[a.h]), dtype=np.int64)

    def deliver(self, receivers: list[int], packet, t: float) -> None:
        """One message to every living agent among its receivers, in one batch."""
        from rescue_des.agents.base import hear_all

        alive, by_human = self.alive, self.by_human
        agents = [a for r in receivers if (a := by_human.get(r)) is not None and alive[r] and a.resting is None]
        if agents:
            hear_all(agents, packet, t)

    # ---- the view (``AgentView``) -----------------------------------------------------------
    @property
    def now(self) -> float:
        return float(self.env.now)

    @property
    def cycle(self) -> int:
        return int(self.env.now // self.dt)

    def until_next_cycle(self) -> float:
        nxt = (int(self.env.now // self.dt) + 1) * self.dt + 1.0
        return max(nxt - float(self.env.now), 1e-6)

    def agents_start_time(self) -> float:
        return self.scenario.run.agents_start_cycle * self.dt + 1.0

    def belief_for(self, human: int) -> Belief:
        return self.belief_store.belief(human, self._fire_rows.get(human, -1))

    def agent_rng(self, human: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence([self.seed, 7919, int(human)]))

    def ideal_route(self, source: int, target: int) -> list[int] | None:
        trees = self.route_trees
        return trees.route(source, target, trees.IDEAL, None, lambda: self.full_matrix)

    def far_fires_seen_from(self, node: int) -> np.ndarray:
        """The fires that show from this node now (``perception.far_fires``)."""
        world = self.world
        if self._far_fires is None:
            self._far_fires = FarFires(self.city.building_xy, float(self.scenario.perception.far_fire_m_per_cycle))
        return self._far_fires.seen_from(self.city.node_xy[node], world.ignited, world.ignition_cycle, self.cycle)

    def true_belief(self, heard: Belief) -> Belief:
        """The world's state now as a belief: every road's passability, every building's
        fieryness, everyone who needs an ambulance and everyone dead, all seen now; the locked
        agents, requests and rescues are ``heard``'s (they are what agents said, not a state of
        the world). What clairvoyant police decide on (``[police] knowledge = "truth"``)."""
        world, t, h = self.world, self.now, self.humans
        b = Belief(self.city.n_roads, self.city.n_buildings)
        b.passable[:] = world.passable_now()
        b.road_seen[:] = t
        b.fieryness[:] = world.fire_state.fieryness
        b.fire_seen[:] = t
        for person in np.flatnonzero(world.needs_ambulance()).tolist():
            b.buried[person] = (int(h.building[person]), float(h.buried[person]), t)
        b.dead = set(np.flatnonzero(~self.alive).tolist())
        b.locked, b.requests, b.rescuing = heard.locked, heard.requests, heard.rescuing
        return b

    def path_counts(self, belief: Belief) -> np.ndarray:
        paths = self.prepared.paths
        return feat.path_counts(
            paths.n_paths, belief, paths.road_path, self.path_geometry, self.city.building_entrance, self.humans.kind
        )

    def wake(self, human: int) -> None:
        agent = self.by_human.get(human)
        resting = agent.resting if agent is not None else None
        if resting is not None and not resting.triggered:
            resting.succeed()
