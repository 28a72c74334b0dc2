"""Creating the responders of a run: one SimPy process per agent, civilians included.

Also builds what the agents share but never change: what is visible from each node, the
path geometry for police features, the distance from every node to the refuges.
"""

from __future__ import annotations

import numpy as np

from rescue_des.agents.ambulance import AmbulanceTeam
from rescue_des.agents.belief import BeliefStore
from rescue_des.agents.civilian import Civilian
from rescue_des.agents.fire_brigade import FireBrigade
from rescue_des.agents.perception import build_sight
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


def start_agents(sim) -> None:
    city = sim.city
    range_m = sim.scenario.perception.range_m
    sim.sight = sim.prepared.memo(("sight", range_m), lambda: build_sight(city, range_m))
    sim.full_matrix = sim.prepared.memo(("full_matrix",), lambda: sim.prepared.graph.matrix(None))
    graph = sim.prepared.graph
    ideal_pred = sim.prepared.memo(("ideal_trees",), lambda: all_ideal_trees(graph, sim.full_matrix))
    # the refuges' distances from every node (what civilians walk toward) direct big maps' searches
    goals = {int(n): sim.refuge_node_distance[i] for i, n in enumerate(sim.refuge_nodes)}
    sim.route_trees = RouteTrees(graph, ideal_pred=ideal_pred, goal_distances=goals)
    sim.path_geometry = sim.prepared.memo(("path_geometry",), lambda: feat.path_geometry(sim.prepared))
    kinds = sim.humans.kind
    # human h's belief is row h of one store; only responders keep fire rows
    responders = np.flatnonzero(kinds != CIVILIAN)
    sim.belief_store = BeliefStore(city.n_roads, city.n_buildings, len(kinds), len(responders))
    sim.fire_rows = {int(h): k for k, h in enumerate(responders)}
    police_humans = np.flatnonzero(kinds == POLICE_FORCE)
    agents = []
    for i, h in enumerate(np.flatnonzero(kinds == FIRE_BRIGADE)):
        agents.append(FireBrigade(sim, h, i))
    for i, h in enumerate(police_humans):
        partition = int(sim.prepared.police_partition[i])
        if sim.police_mode == "none":
            agents.append(IdlePolice(sim, h, i, partition, make_learner("uniform", sim.scenario, None)))
        else:
            store = sim.coefficients_in or {}
            # a police's own entry, else the store's α for every police (fixed α rows)
            stored = store.get("police", {}).get(str(i)) or ({"alpha": store["alpha"]} if "alpha" in store else None)
            learner = make_learner(sim.police_mode, sim.scenario, stored)
            agents.append(PoliceForce(sim, h, i, partition, learner))
    for i, h in enumerate(np.flatnonzero(kinds == AMBULANCE_TEAM)):
        agents.append(AmbulanceTeam(sim, h, i))
    civilians = [Civilian(sim, h, i) for i, h in enumerate(np.flatnonzero(kinds == CIVILIAN))]
    sim.agents = agents
    sim.civilian_agents = civilians
    sim.by_human = {a.h: a for a in agents + civilians}
    sim.police = [a for a in agents if isinstance(a, PoliceForce)]
    sim.n_agents = len(agents)
    sim.waiting = WaitingCivilians(sim)
    for a in agents + civilians:
        sim.env.process(a.run())
    sim.env.process(sim.waiting.run())


def path_counts(sim, belief) -> np.ndarray:
    return feat.path_counts(
        sim.prepared.paths.n_paths,
        belief,
        sim.prepared.paths.road_path,
        sim.path_geometry,
        sim.city.building_entrance,
        sim.humans.kind,
    )
