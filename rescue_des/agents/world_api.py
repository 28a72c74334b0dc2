"""The few ways agents touch the world, mixed into the simulation: one place per kind of change.

Agents read their belief to decide and call these to act; each keeps the world's arrays
consistent (a carried person moves with its ambulance; water goes through the fire model).
"""

from __future__ import annotations

import numpy as np

from rescue_des.agents.belief import Belief
from rescue_des.hazards import fire
from rescue_des.world import CIVILIAN


class AgentWorldAPI:
    # ---- time -----------------------------------------------------------------------------
    def until_next_cycle(self) -> float:
        nxt = (self.cycle + 1) * self.dt + 1.0
        return max(nxt - self.now, 1e-6)

    def agents_start_time(self) -> float:
        return self.scenario.run.agents_start_cycle * self.dt + 1.0

    def agent_rng(self, human: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence([self.seed, 7919, int(human)]))

    # ---- who hears -------------------------------------------------------------------------
    def by_human_agents(self):
        return (a.h for a in self.agents if self.alive[a.h])

    def _deliver_all(self, receivers: list[int], packet, t: float) -> None:
        """One message to every living agent among its receivers, in one batch."""
        from rescue_des.agents.base import hear_all

        alive, by_human = self.alive, self.by_human
        agents = [a for r in receivers if (a := by_human.get(r)) is not None and alive[r] and a.resting is None]
        if agents:
            hear_all(agents, packet, t)

    def path_counts(self, belief) -> np.ndarray:
        from rescue_des.agents.population import path_counts

        return path_counts(self, belief)

    # ---- roads ----------------------------------------------------------------------------
    def passable_now(self) -> np.ndarray:
        if self._passable_cache is None:
            self._passable_cache = self.roads.passable()
        return self._passable_cache

    def roads_changed(self) -> None:
        self._passable_cache = None

    def ideal_route(self, source: int, target: int) -> list[int] | None:
        """The shortest route ignoring every blockade (what a locked agent asks to open)."""
        trees = self.route_trees
        return trees.route(source, target, trees.IDEAL, None, lambda: self.full_matrix)

    # ---- buildings and water --------------------------------------------------------------
    def far_fires_seen_from(self, node: int) -> np.ndarray:
        """The fires that show from this node now (``perception.far_fires``)."""
        if self._far_fires is None:
            from rescue_des.agents.perception import FarFires

            m = float(self.scenario.perception.far_fire_m_per_cycle)
            self._far_fires = FarFires(self.city.building_xy, m)
        return self._far_fires.seen_from(self.city.node_xy[node], self.ignited, self.ignition_cycle, self.cycle)

    def pour_water(self, building: int, amount: float) -> float:
        self.fire_state, used = fire.apply_water(self.fire_state, int(building), float(amount), self.fire_params)
        return float(used)

    def nearest_water(self, node: int) -> tuple[int | None, float]:
        """Node of the nearest refuge entrance or hydrant, as the crow flies, and its refill rate per
        cycle. A hydrant that refills slower than a refuge counts √(refuge rate / hydrant rate) times
        its distance (ours: 1.12 with RCRS's 10000 and 8000, so a refuge a little farther wins)."""
        refuge_rate, hydrant_rate = self.fire_params.refill_refuge, self.fire_params.refill_hydrant
        xy = self.city.node_xy[node]
        best, rate, best_d = None, 0.0, np.inf
        for n in self.refuge_nodes:
            d = float(np.linalg.norm(self.city.node_xy[n] - xy))
            if d < best_d:
                best, rate, best_d = int(n), refuge_rate, d
        hydrant_factor = (refuge_rate / hydrant_rate) ** 0.5
        for n in self.hydrant_nodes:
            d = float(np.linalg.norm(self.city.node_xy[n] - xy)) * hydrant_factor
            if d < best_d:
                best, rate, best_d = int(n), hydrant_rate, d
        return best, rate

    # ---- people ---------------------------------------------------------------------------
    def humans_in(self, buildings: np.ndarray) -> list[int]:
        """People inside these buildings (not those being carried)."""
        occ = self.occupants()
        out: list[int] = []
        for b in buildings.tolist():
            out.extend(occ.get(b, ()))
        return out

    def occupants(self) -> dict[int, list[int]]:
        if self._occupants is None:
            occ: dict[int, list[int]] = {}
            for h, b in enumerate(self.humans.building.tolist()):
                if b >= 0:
                    occ.setdefault(b, []).append(h)
            self._occupants = occ
        return self._occupants

    def moved_buildings(self) -> None:
        self._occupants = None
        self._beds = None

    def hurt(self, human: int) -> bool:
        """Whether the person's damage is growing (any damage rate above 0)."""
        d = self.damage
        return bool(d.collapse[human] > 0 or d.bury[human] > 0 or d.fire[human] > 0)

    def waits_for_ambulance(self, human: int) -> bool:
        """A living civilian, free of debris but hurt, inside a building that is not a refuge: it
        cannot walk (*RCRS* traffic3 moves no civilian with damage > 0) and waits to be carried."""
        h = self.humans
        return bool(
            self.alive[human]
            and h.kind[human] == CIVILIAN
            and h.buried[human] <= 0
            and h.building[human] >= 0
            and h.carried_by[human] < 0
            and not self.refuge_mask[h.building[human]]
            and self.hurt(human)
        )

    def hurt_all(self) -> np.ndarray:
        """``hurt`` for every human at once."""
        d = self.damage
        return (d.collapse > 0) | (d.bury > 0) | (d.fire > 0)

    def in_refuge_all(self) -> np.ndarray:
        """``in_refuge`` for every human at once."""
        h = self.humans
        inside = h.building >= 0
        out = np.zeros(h.n, bool)
        out[inside] = self.refuge_mask[h.building[inside]]
        return out

    def needs_ambulance(self) -> np.ndarray:
        """Per human, whether an agent looking at it would report it to the ambulances: alive in
        a building, not carried, and buried or (``waits_for_ambulance``) hurt and waiting."""
        h = self.humans
        waits = (h.kind == CIVILIAN) & (h.buried <= 0) & ~self.in_refuge_all() & self.hurt_all()
        return self.alive & (h.building >= 0) & (h.carried_by < 0) & ((h.buried > 0) | waits)

    def true_belief(self, heard) -> Belief:
        """The world's state now as a belief: every road's passability, every building's
        fieryness, everyone who needs an ambulance and everyone dead, all seen now; the locked
        agents, requests and rescues are ``heard``'s (they are what agents said, not a state of
        the world). What clairvoyant police decide on (``[police] knowledge = "truth"``)."""
        t, h = self.now, self.humans
        b = Belief(self.city.n_roads, self.city.n_buildings)
        b.passable[:] = self.passable_now()
        b.road_seen[:] = t
        b.fieryness[:] = self.fire_state.fieryness
        b.fire_seen[:] = t
        for person in np.flatnonzero(self.needs_ambulance()).tolist():
            b.buried[person] = (int(h.building[person]), float(h.buried[person]), t)
        b.dead = set(np.flatnonzero(~self.alive).tolist())
        b.locked, b.requests, b.rescuing = heard.locked, heard.requests, heard.rescuing
        return b

    def unbury(self, human: int, amount: float) -> None:
        self.humans.buried[human] = max(0.0, float(self.humans.buried[human]) - amount)

    def carried_by_any(self) -> set[int]:
        return set(self.carrying.values())

    def load(self, ambulance: int, human: int) -> None:
        h = self.humans
        self.moved_buildings()
        h.building[human] = -1
        h.carried_by[human] = ambulance
        h.node[human] = h.node[ambulance]
        h.place(human, h.xy_of(ambulance, self.now), self.now)
        self.carrying[ambulance] = human
        agent = self.by_human.get(human)
        resting = agent.resting if agent is not None else None
        if resting is not None and not resting.triggered:
            resting.succeed()  # a civilian asleep in a refuge takes part again

    def unload(self, ambulance: int, refuge: int | None) -> None:
        human = self.carrying.pop(ambulance, None)
        if human is None:
            return
        h = self.humans
        h.carried_by[human] = -1
        if refuge is not None:
            self.enter_refuge(human, refuge)
        else:
            h.place(human, self.city.node_xy[h.node[ambulance]], self.now)

    def leave_building(self, human: int) -> None:
        h = self.humans
        self.moved_buildings()
        h.building[human] = -1
        h.place(human, self.city.node_xy[h.node[human]], self.now)

    def enter_refuge(self, human: int, refuge: int | None) -> None:
        if refuge is None:
            return
        h = self.humans
        self.moved_buildings()
        h.building[human] = refuge
        h.node[human] = self.city.building_entrance[refuge]
        h.place(human, self.city.building_xy[refuge], self.now)

    def in_refuge(self, human: int) -> bool:
        b = int(self.humans.building[human])
        return b >= 0 and bool(self.refuge_mask[b])

    def nearest_refuge_node(self, node: int) -> int | None:
        """Entrance of the nearest refuge with a free bed (of any refuge when all are full)."""
        if len(self.refuge_nodes) == 0:
            return None
        has_bed = self.refuge_nodes_with_bed()  # (re)builds the per-node answers when beds changed
        best = self._nearest_refuge.get(node)
        if best is None:
            best = self._nearest_refuge[node] = self._nearest_refuge_node(node, has_bed)
        return best

    def _nearest_refuge_node(self, node: int, has_bed: np.ndarray) -> int:
        d = self.refuge_node_distance[:, node].copy()
        if has_bed.any():
            d[~has_bed] = np.inf
        k = int(np.argmin(d))
        if not np.isfinite(d[k]):
            xy = self.city.node_xy[node]
            straight = np.linalg.norm(self.city.node_xy[self.refuge_nodes] - xy, axis=1)
            if has_bed.any():
                straight[~has_bed] = np.inf
            k = int(np.argmin(straight))
        return int(self.refuge_nodes[k])

    def refuge_nodes_with_bed(self) -> np.ndarray:
        """Per refuge node, whether a refuge there has a free bed; kept until someone enters,
        leaves or dies (``moved_buildings``, deaths) since every civilian asks each turn."""
        if self._beds is None:
            beds = np.array(
                [any(self.refuge_has_bed(int(r)) for r in self.refuges_at_node[n]) for n in self.refuge_nodes], bool
            )
            if not np.array_equal(beds, self._beds_before):  # the nearest refuges follow the free beds only
                self._nearest_refuge = {}
            self._beds = self._beds_before = beds
        return self._beds

    def refuge_at(self, node: int) -> int | None:
        """The refuge whose entrance is this node with a free bed (first by index), else None."""
        for r in self.city.refuges:
            if self.city.building_entrance[r] == node and self.refuge_has_bed(int(r)):
                return int(r)
        return None

    def refuge_has_bed(self, refuge: int) -> bool:
        beds = self.refuge_capacity.get(refuge, -1)
        if beds < 0:
            return True
        return int(np.count_nonzero((self.humans.building == refuge) & self.alive)) < beds
