"""What one agent knows: what it saw and what it was told, each with the time it learned it.

Decisions read the belief only, never the world. Arrays for the many (roads, buildings),
dicts for the few (buried people, locked agents, requests). ``version`` changes whenever
the known blockades change, so routes can be cached between changes.

The beliefs of a run's agents are rows of one ``BeliefStore``, so that a message heard by
many updates all their arrays in one numpy pass (``BeliefStore.hear``); a ``Belief`` alone
(tests, tools) owns its arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rescue_des.hazards.fire import BURNING_HEAVY, BURNING_LITTLE

UNKNOWN = -1.0


class BeliefStore:
    """Road and fire knowledge of many agents, one row each. Civilians have no fire rows:
    they never look at fires (they report nothing and only walk to refuges)."""

    def __init__(self, n_roads: int, n_buildings: int, road_rows: int, fire_rows: int) -> None:
        self.n_roads, self.n_buildings = n_roads, n_buildings
        self.passable = np.full((road_rows, n_roads), UNKNOWN)
        self.road_seen = np.full((road_rows, n_roads), -np.inf)
        self.fieryness = np.full((fire_rows, n_buildings), -1, np.int8)
        self.fire_seen = np.full((fire_rows, n_buildings), -np.inf)

    def belief(self, row: int, fire_row: int = -1) -> Belief:
        return Belief(self.n_roads, self.n_buildings, store=self, row=row, fire_row=fire_row)

    def hear_roads(self, beliefs: Sequence[Belief], roads: np.ndarray, passable: np.ndarray, seen: np.ndarray) -> None:
        """``Belief.learn_roads_at`` for every belief at once (all rows of this store)."""
        if len(roads) == 0 or not beliefs:
            return
        rows = np.fromiter((b.row for b in beliefs), np.int64, len(beliefs))
        at = rows[:, None], roads[None, :]
        newer = self.road_seen[at] <= seen
        if not newer.any():
            return
        old = self.passable[at]
        value = passable.astype(float)
        i, j = np.nonzero(newer)  # row-major: each row's items in message order, as one by one
        self.passable[rows[i], roads[j]] = value[j]
        self.road_seen[rows[i], roads[j]] = seen[j]
        was, now = old == 0, value == 0
        flipped = (newer & (was != now)).any(axis=1)
        if flipped.any():
            opened = (newer & was & ~now).any(axis=1)
            for k in np.flatnonzero(flipped).tolist():
                b = beliefs[k]
                b.version += 1
                if opened[k]:
                    b.last_opening = b.version

    def hear_fires(
        self, beliefs: Sequence[Belief], buildings: np.ndarray, fieryness: np.ndarray, seen: np.ndarray
    ) -> None:
        """``Belief.learn_fires`` (one time per building) for every belief that knows fires."""
        beliefs = [b for b in beliefs if b.fire_row >= 0]
        if len(buildings) == 0 or not beliefs:
            return
        rows = np.fromiter((b.fire_row for b in beliefs), np.int64, len(beliefs))
        at = rows[:, None], buildings[None, :]
        i, j = np.nonzero(self.fire_seen[at] <= seen)
        self.fieryness[rows[i], buildings[j]] = fieryness[j]
        self.fire_seen[rows[i], buildings[j]] = seen[j]


@dataclass
class Belief:
    n_roads: int
    n_buildings: int
    store: BeliefStore | None = field(default=None, repr=False, compare=False)
    row: int = -1  # this belief's rows in ``store``
    fire_row: int = -1
    passable: np.ndarray = field(init=False)  # (R,) 1 passable, 0 blocked, -1 unknown (routing treats as open)
    road_seen: np.ndarray = field(init=False)  # (R,) when learned, -inf never
    fieryness: np.ndarray = field(init=False)  # (B,) last known fieryness, -1 unknown
    fire_seen: np.ndarray = field(init=False)
    # people who need an ambulance: human → (building, buriedness, t); buriedness 0 = hurt, waits to be carried
    buried: dict[int, tuple[int, float, float]] = field(default_factory=dict)
    locked: dict[int, tuple[int, int, float]] = field(default_factory=dict)  # agent → (road, kind, t)
    requests: dict[int, set[int]] = field(default_factory=dict)  # road → requesting humans
    rescuing: dict[int, tuple[int, float]] = field(default_factory=dict)  # ambulance → (human, t)
    dead: set[int] = field(default_factory=set)
    # human → when the belief last learned that the person needs no ambulance (dug out unhurt,
    # loaded by a team): a report older than that does not bring the person back
    helped: dict[int, float] = field(default_factory=dict)
    version: int = 0
    last_opening: int = 0  # the version at which a road last stopped being known blocked
    _blocked_version: int = field(default=-1, init=False, repr=False)
    _blocked: np.ndarray = field(init=False, repr=False)
    _blocked_key: bytes = field(default=b"", init=False, repr=False)
    _blocked_roads: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.store is not None:
            self.passable = self.store.passable[self.row]
            self.road_seen = self.store.road_seen[self.row]
            if self.fire_row >= 0:
                self.fieryness = self.store.fieryness[self.fire_row]
                self.fire_seen = self.store.fire_seen[self.fire_row]
            return
        self.fire_row = 0  # a belief of its own knows fires
        self.passable = np.full(self.n_roads, UNKNOWN)
        self.road_seen = np.full(self.n_roads, -np.inf)
        self.fieryness = np.full(self.n_buildings, -1, np.int8)
        self.fire_seen = np.full(self.n_buildings, -np.inf)

    def blocked_mask(self) -> np.ndarray:
        """The roads known blocked (kept per ``version``: read it, do not write it)."""
        if self._blocked_version != self.version:
            self._blocked = self.passable == 0
            self._blocked_roads = np.flatnonzero(self._blocked)
            self._blocked_key = self._blocked_roads.tobytes()
            self._blocked_version = self.version
        return self._blocked

    def blocked_roads(self) -> np.ndarray:
        """Indices of the roads known blocked, ascending (kept like ``blocked_mask``)."""
        self.blocked_mask()
        return self._blocked_roads

    def blocked_key(self) -> bytes:
        """The known blocked set as bytes: equal keys, equal routes (``RouteTrees``)."""
        self.blocked_mask()
        return self._blocked_key

    def learn_roads(self, roads: np.ndarray, passable: np.ndarray, t: float) -> np.ndarray:
        """Record road states seen at time t; returns the roads whose known state changed."""
        newer = self.road_seen[roads] <= t
        if not newer.all():
            roads, passable = roads[newer], passable[newer]
        old = self.passable[roads]
        value = passable.astype(float)
        differs = old != value
        self.passable[roads] = value
        self.road_seen[roads] = t
        if not differs.any():  # the usual look: nothing new, and so no change of the blocked set
            return roads[:0]
        if ((old == 0) != (value == 0)).any():
            self.version += 1  # only a change of the blocked set changes routes
            if ((old == 0) & (value != 0)).any():
                self.last_opening = self.version
        return roads[differs]

    def learn_road(self, road: int, passable: bool, t: float) -> bool:
        """``learn_roads`` for one road with Python scalars; returns whether its state changed."""
        if self.road_seen[road] > t:
            return False
        old = float(self.passable[road])
        value = 1.0 if passable else 0.0
        self.passable[road] = value
        self.road_seen[road] = t
        if (old == 0) != (value == 0):
            self.version += 1
            if old == 0:
                self.last_opening = self.version
        return old != value

    def learn_roads_at(self, roads: np.ndarray, passable: np.ndarray, seen: np.ndarray) -> None:
        """Told road states, each learned by its sender at its own time; newer knowledge wins."""
        newer = self.road_seen[roads] <= seen
        roads, passable, seen = roads[newer], passable[newer], seen[newer]
        if len(roads) == 0:
            return
        old = self.passable[roads]
        value = passable.astype(float)
        self.passable[roads] = value
        self.road_seen[roads] = seen
        if np.any((old == 0) != (value == 0)):
            self.version += 1
            if np.any((old == 0) & (value != 0)):
                self.last_opening = self.version

    def learn_fires(self, buildings: np.ndarray, fieryness: np.ndarray, t) -> np.ndarray:
        """Record fieryness learned at time ``t`` (a number, or one time per building)."""
        newer = self.fire_seen[buildings] <= t
        if not newer.all():
            t = t[newer] if np.ndim(t) else t
            buildings, fieryness = buildings[newer], fieryness[newer]
        changed = buildings[self.fieryness[buildings] != fieryness]
        self.fieryness[buildings] = fieryness
        self.fire_seen[buildings] = t
        return changed

    def burning(self) -> np.ndarray:
        f = self.fieryness
        return np.flatnonzero((f >= BURNING_HEAVY) & (f <= BURNING_LITTLE))

    def learn_buried(self, human: int, building: int, buriedness: float, t: float, hurt: bool = False) -> bool:
        """A person who needs an ambulance: buried (buriedness > 0), or ``hurt`` — a civilian dug
        out or never buried but injured, who cannot walk and waits to be carried (buriedness 0).
        Returns whether the belief changed."""
        old = self.buried.get(human)
        if old is not None and old[2] > t:
            return False
        if buriedness <= 0 and not hurt:
            return self.forget_victim(human, t)
        if self.helped.get(human, -np.inf) >= t:  # news from before the person was helped
            return False
        self.buried[human] = (building, buriedness, t)
        return old is None or old[1] != buriedness

    def forget_victim(self, human: int, t: float) -> bool:
        """The person needs no ambulance since ``t``; returns whether the belief had them."""
        self.helped[human] = max(t, self.helped.get(human, -np.inf))
        return self.buried.pop(human, None) is not None

    def learn_dead(self, human: int) -> None:
        """A death: no more a victim, nor locked (a locked agent's request goes with it)."""
        self.dead.add(human)
        self.buried.pop(human, None)
        self.unlock(human)

    def unlock(self, agent: int) -> None:
        """The agent is no longer locked: its entry and its request go."""
        entry = self.locked.pop(agent, None)
        if entry is not None:
            self.withdraw_request(entry[0], agent)

    def add_request(self, road: int, requester: int) -> None:
        self.requests.setdefault(road, set()).add(requester)

    def withdraw_request(self, road: int, requester: int) -> None:
        who = self.requests.get(road)
        if who is not None:
            who.discard(requester)
            if not who:
                del self.requests[road]

    def note_locked(self, agent: int, road: int, kind: int, t: float) -> None:
        """Heard that ``agent`` is locked behind ``road`` (since ``t``): it asks for that road now,
        and no longer for the one it was locked behind before (an older report changes nothing)."""
        old = self.locked.get(agent)
        if old is not None:
            if old[2] > t:
                return
            if old[0] != road:
                self.unlock(agent)
        self.locked[agent] = (road, kind, t)
        self.add_request(road, agent)

    def drop_requests(self, roads) -> None:
        """The roads are open: their requests go, and so do the agents locked behind them."""
        for r in roads:
            self.requests.pop(int(r), None)
        if self.locked:
            opened = {int(r) for r in roads}
            for agent in [a for a, (road, _, _) in self.locked.items() if road in opened]:
                del self.locked[agent]
