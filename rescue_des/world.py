"""The mutable state of one run: buildings' fire, roads' blockades, humans.

Arrays indexed like the ``City``; the hazard models are pure functions and the world just
holds their current output. Agents change the world only through the few methods here
(clear, water, rescue, carry), so that every change is one place to read.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rescue_des.city.prepared import PreparedCity
from rescue_des.hazards import collapse

CIVILIAN, FIRE_BRIGADE, POLICE_FORCE, AMBULANCE_TEAM = 0, 1, 2, 3
KIND_NAMES = ("civilian", "fire_brigade", "police_force", "ambulance_team")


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
