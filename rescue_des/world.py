"""The mutable state of one run: buildings' fire, roads' blockades, humans; and the ways to change it.

Arrays indexed like the ``City``; the hazard models are pure functions and ``World`` holds
their current output. Agents change the world only through ``World``'s methods (walk, clear,
water, dig, carry, enter and leave buildings), so that every change is one place to read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from rescue_des.city.prepared import PreparedCity
from rescue_des.hazards import collapse, fire, injury


class Kind(IntEnum):
    """What a human is (``Humans.kind``): civilians first, then the three kinds of agent."""

    CIVILIAN = 0
    FIRE_BRIGADE = 1
    POLICE_FORCE = 2
    AMBULANCE_TEAM = 3


#: the kinds as plain ints, for arrays: numpy compares an array with an int many times faster than
#: with an enum member, and agents compare kinds at every look
CIVILIAN, FIRE_BRIGADE, POLICE_FORCE, AMBULANCE_TEAM = (int(k) for k in Kind)
KIND_NAMES = tuple(k.name.lower() for k in Kind)
HP_START = 10000  # everyone's health at the start (RCRS)


class Clock:
    """Simulated time: cycle ``t`` starts at ``t × dt`` seconds."""

    __slots__ = ("dt", "env")

    def __init__(self, env, dt: float) -> None:
        self.env, self.dt = env, dt

    @property
    def now(self) -> float:
        return float(self.env.now)

    @property
    def cycle(self) -> int:
        return int(self.env.now // self.dt)


@dataclass
class Humans:
    """Everyone: civilians first, then fire brigades, police forces, ambulance teams."""

    kind: np.ndarray  # (H,) int8
    building: np.ndarray  # (H,) building index, -1 when outside
    node: np.ndarray  # (H,) the node where the human stands (a building's entrance when inside)
    buried: np.ndarray  # (H,) buriedness, 0 = free
    carried_by: np.ndarray  # (H,) human index of the carrying ambulance, -1
    # straight-line motion, for smooth positions between events
    from_xy: np.ndarray  # (H, 2)
    to_xy: np.ndarray  # (H, 2)
    t0: np.ndarray  # (H,)
    t1: np.ndarray  # (H,)
    placed: int = 0  # counts the jumps (``place``); moves keep the position of their start time

    @property
    def n(self) -> int:
        return len(self.kind)

    def xy_at(self, t: float) -> np.ndarray:
        span = np.maximum(self.t1 - self.t0, 1e-9)
        s = np.clip((t - self.t0) / span, 0.0, 1.0)[:, None]
        return self.from_xy + (self.to_xy - self.from_xy) * s

    def place(self, h: int, xy: np.ndarray, t: float) -> None:
        self.placed += 1
        self.from_xy[h] = xy
        self.to_xy[h] = xy
        self.t0[h] = t
        self.t1[h] = t

    def xy_of(self, h: int, t: float) -> np.ndarray:
        """Where one human is at time t (``xy_at`` for everyone)."""
        return np.array(self._xy_of(h, t))

    def _xy_of(self, h: int, t: float) -> tuple[float, float]:
        """``xy_of`` in Python floats: the same float operations as ``xy_at``'s row, without
        numpy's overhead on scalars (every move starts with it)."""
        t0, t1 = float(self.t0[h]), float(self.t1[h])
        s = min(max((t - t0) / max(t1 - t0, 1e-9), 0.0), 1.0)
        (fx, fy), (tx, ty) = self.from_xy[h].tolist(), self.to_xy[h].tolist()
        return fx + (tx - fx) * s, fy + (ty - fy) * s

    def start_move(self, h: int, to_xy: np.ndarray, t0: float, t1: float) -> None:
        """Set off at ``t0``: the position at ``t0`` is unchanged (``xy_at`` caches rely on it)."""
        self.from_xy[h] = self._xy_of(h, t0)
        self.to_xy[h] = to_xy
        self.t0[h] = t0
        self.t1[h] = t1


def make_humans(prepared: PreparedCity) -> Humans:
    city = prepared.city
    pop = city.population
    civ_nodes = city.building_entrance[pop.civilians]
    groups = [
        (CIVILIAN, civ_nodes, pop.civilians),
        (FIRE_BRIGADE, pop.fire_brigades, None),
        (POLICE_FORCE, pop.police_forces, None),
        (AMBULANCE_TEAM, pop.ambulance_teams, None),
    ]
    kind = np.concatenate([np.full(len(n), k, np.int8) for k, n, _ in groups])
    node = np.concatenate([np.asarray(n, np.int64) for _, n, _ in groups])
    building = np.concatenate(
        [np.asarray(b, np.int64) if b is not None else np.full(len(n), -1, np.int64) for _, n, b in groups]
    )
    xy = np.where((building >= 0)[:, None], city.building_xy[np.maximum(building, 0)], city.node_xy[node])
    h = len(kind)
    return Humans(
        kind=kind,
        building=building,
        node=node,
        buried=np.zeros(h),
        carried_by=np.full(h, -1, np.int64),
        from_xy=xy.copy(),
        to_xy=xy.copy(),
        t0=np.zeros(h),
        t1=np.zeros(h),
    )


@dataclass
class Roads:
    """Blockades: a width over a blocked length; the width shrinks in proportion as the repair
    cost (width × blocked length, m²) is cleared."""

    width: np.ndarray
    length: np.ndarray
    passage_width: float = collapse.PASSAGE_WIDTH
    lanes: np.ndarray | None = None  # (R, 2) under the lanes rule (``collapse.passable``)
    block0: np.ndarray = field(init=False)
    block: np.ndarray = field(init=False)
    blocked_length: np.ndarray = field(init=False)
    cost0: np.ndarray = field(init=False)
    cost: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.set_blocks(np.zeros_like(self.width))

    def set_blocks(self, block: np.ndarray, blocked_length: np.ndarray | None = None) -> None:
        """New blockades; without a blocked length a block covers its whole road (legacy maps)."""
        self.block0 = np.clip(np.asarray(block, dtype=float), 0.0, self.width)
        self.block = self.block0.copy()
        full = self.length if blocked_length is None else np.minimum(blocked_length, self.length)
        self.blocked_length = np.where(self.block0 > 0, full, 0.0)
        self.cost0 = collapse.repair_cost(self.block0, self.blocked_length)
        self.cost = self.cost0.copy()

    def add_blocks(self, extra: np.ndarray, extra_length: np.ndarray | None = None) -> np.ndarray:
        """An aftershock or a script brings more debris (the wider block wins); returns the roads
        it newly made impassable."""
        before = self.passable()
        extra = np.asarray(extra, dtype=float)
        extra_length = self.length if extra_length is None else extra_length
        wider = extra > self.block
        block = np.where(wider, extra, self.block)
        length = np.where(wider, np.maximum(extra_length, self.blocked_length), self.blocked_length)
        self.set_blocks(block, length)
        return before & ~self.passable()

    def passable(self) -> np.ndarray:
        return collapse.passable(self.width, self.block, self.passage_width, self.lanes)

    def clear(self, road: int, m2: float) -> float:
        """Remove up to ``m2`` of repair cost from a road; returns what was cleared."""
        done = min(m2, float(self.cost[road]))
        self.cost[road] -= done
        if self.cost[road] <= 1e-9:
            self.cost[road] = 0.0
            self.block[road] = 0.0
        else:
            self.block[road] = self.block0[road] * self.cost[road] / self.cost0[road]
        return done


class World:
    """Everything of a run that changes, and the only ways it changes.

    The hazard processes (``physics``) write the fire, the damage and the deaths; agents call
    the methods below, each of which keeps the arrays consistent (a carried person moves with
    its ambulance, water goes through the fire model, a cleared road drops the passability
    that everyone shares)."""

    def __init__(self, prepared: PreparedCity, scenario, fire_params: fire.FireParams, clock: Clock) -> None:
        city = self.city = prepared.city
        self.clock, self.fire_params = clock, fire_params
        # buildings
        self.non_flammable = city.special_buildings()
        self.fire_state = fire.init_fire(
            city.building_ground_area, city.building_floors, city.building_material, self.non_flammable, fire_params
        )
        fp = fire_params
        self.fire_weights = prepared.memo(
            ("fire_weights", fp.neighbour_radius, fp.sectors, fp.min_distance),
            lambda: fire.neighbour_weights(city.building_xy, city.building_ground_area, city.building_perimeter, fp),
        )
        self.wall_area = fire.wall_area(city.building_perimeter, city.building_floors, fp)
        self.brokenness = np.zeros(city.n_buildings)
        self.ignition_cycle = np.full(city.n_buildings, -1, np.int64)  # first cycle on fire, -1 never
        self.ignited = np.zeros(0, np.int64)
        self.refuge_mask = np.zeros(city.n_buildings, bool)
        self.refuge_mask[city.refuges] = True
        # roads
        self.roads = Roads(city.road_width.astype(float), city.road_length.astype(float))
        self.roads.passage_width = scenario.disaster.passage_width
        self.roads.lanes = collapse.lanes_for(scenario.disaster.passage, city.road_lanes)
        self.road_walkers: dict[int, list[tuple[float, int]]] = {}  # road → (time, human) of every pass
        # people
        self.humans = make_humans(prepared)
        self.damage = injury.DamageState.new(self.humans.n, hp=HP_START)
        self.alive = np.ones(self.humans.n, bool)  # changed in place only: views of the world hold it
        self.is_civilian = self.humans.kind == CIVILIAN
        self.carrying: dict[int, int] = {}  # ambulance → the person on board
        # refuges and hydrants
        self.refuge_nodes, self.refuge_node_distance = prepared.refuge_distances()
        self.hydrant_nodes = np.unique(city.road_head[city.hydrants]).astype(np.int64)
        self.refuges_at_node = {
            int(n): [int(r) for r in city.refuges if city.building_entrance[r] == n] for n in self.refuge_nodes
        }
        beds = city.refuge_beds if city.refuge_beds is not None else np.full(len(city.refuges), -1)
        self.refuge_capacity = {int(r): int(b) for r, b in zip(city.refuges, beds, strict=True)}
        # answers kept until what they depend on changes
        self._passable: np.ndarray | None = None
        self._occupants: dict[int, list[int]] | None = None
        self._beds: np.ndarray | None = None  # per refuge node: a refuge there has a free bed
        self._beds_before: np.ndarray | None = None
        self._nearest_refuge: dict[int, int] = {}  # node → nearest refuge node, while the free beds stay

    # ---- roads ----------------------------------------------------------------------------
    def passable_now(self) -> np.ndarray:
        """Every road's passability, kept until a road changes (``roads_changed``)."""
        if self._passable is None:
            self._passable = self.roads.passable()
        return self._passable

    def roads_changed(self) -> None:
        self._passable = None

    def clear_road(self, road: int, m2: float) -> float:
        """A police removes up to ``m2`` of the road's blockade; returns what it removed."""
        done = self.roads.clear(road, m2)
        self.roads_changed()
        return done

    def set_off(self, human: int, road: int, to_node: int, duration: float) -> None:
        """``human`` walks ``road`` toward ``to_node`` from now on, ``duration`` seconds; the
        person it carries goes with it, and the road logs the pass (an opened path's reward)."""
        now = self.clock.now
        xy = self.city.node_xy[to_node]
        self.humans.start_move(human, xy, now, now + duration)
        carried = self.carrying.get(human)
        if carried is not None:
            self.humans.start_move(carried, xy, now, now + duration)
        self.road_walkers.setdefault(road, []).append((now, human))

    def arrive(self, human: int, node: int) -> None:
        """The walk of ``set_off`` ends at ``node`` (with the person carried)."""
        self.humans.node[human] = node
        carried = self.carrying.get(human)
        if carried is not None:
            self.humans.node[carried] = node

    # ---- buildings and water --------------------------------------------------------------
    def burning_mask(self) -> np.ndarray:
        f = self.fire_state.fieryness
        return (f >= fire.BURNING_HEAVY) & (f <= fire.BURNING_LITTLE)

    def note_ignitions(self) -> None:
        """Remember the cycle each building first caught fire (what far-fire sight needs)."""
        new = np.flatnonzero(self.burning_mask() & (self.ignition_cycle < 0))
        if len(new):
            self.ignition_cycle[new] = self.clock.cycle
            self.ignited = np.flatnonzero(self.ignition_cycle >= 0)

    def pour_water(self, building: int, amount: float) -> float:
        """Water on a building, through the fire model; returns what it used."""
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

    def record_deaths(self, died: np.ndarray) -> None:
        """These people died (the damage process): a refuge bed may be free again."""
        self.alive &= ~died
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

    def unbury(self, human: int, amount: float) -> None:
        self.humans.buried[human] = max(0.0, float(self.humans.buried[human]) - amount)

    def carried_by_any(self) -> set[int]:
        return set(self.carrying.values())

    def load(self, ambulance: int, human: int) -> None:
        h, now = self.humans, self.clock.now
        self.moved_buildings()
        h.building[human] = -1
        h.carried_by[human] = ambulance
        h.node[human] = h.node[ambulance]
        h.place(human, h.xy_of(ambulance, now), now)
        self.carrying[ambulance] = human

    def unload(self, ambulance: int, refuge: int | None) -> None:
        human = self.carrying.pop(ambulance, None)
        if human is None:
            return
        h = self.humans
        h.carried_by[human] = -1
        if refuge is not None:
            self.enter_refuge(human, refuge)
        else:
            h.place(human, self.city.node_xy[h.node[ambulance]], self.clock.now)

    def leave_building(self, human: int) -> None:
        h = self.humans
        self.moved_buildings()
        h.building[human] = -1
        h.place(human, self.city.node_xy[h.node[human]], self.clock.now)

    def enter_refuge(self, human: int, refuge: int | None) -> None:
        if refuge is None:
            return
        h = self.humans
        self.moved_buildings()
        h.building[human] = refuge
        h.node[human] = self.city.building_entrance[refuge]
        h.place(human, self.city.building_xy[refuge], self.clock.now)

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
