"""Communication channels (docs/model.md, Communication): voice and radio, with delay, range, budget and dropout.

A message carries a list of report items (8 bytes each plus a 4-byte header). Its fate is
decided when it is sent (channel down, failure, over budget) or when it arrives after the
channel's delay (each receiver in reach may still miss it: dropout). Delivery is a SimPy
timeout with a callback, so a message costs no process of its own. Every message becomes
one ``Message`` event when its fate is known.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from rescue_des.events import Message

HEADER_BYTES = 4
ITEM_BYTES = 8


@dataclass(frozen=True)
class Item:
    """One fact: ``topic`` about ``subject`` (a road, building or human index) with a value."""

    topic: str  # "blockade" | "cleared" | "fire" | "buried" | "locked" | "clear_request" | "rescuing" | "help"
    subject: int
    value: float
    extra: int = -1  # e.g. the building of a buried human, the kind of a locked agent
    seen: float = 0.0  # when the sender learned it


class Packet(list):
    """The items of one message, with the arrays every receiver needs built once per message."""

    _roads: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    _fires: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    _cleared: frozenset[int] | None = None
    _others: list[Item] | None = None
    _reports: int | None = None
    _named_blocked: list[tuple[int, float]] | None = None
    _topics: frozenset[str] | None = None

    def topics(self) -> frozenset[str]:
        """The topics of its items (most messages carry one or two: a call for help, a report)."""
        if self._topics is None:
            self._topics = frozenset(it.topic for it in self)
        return self._topics

    def road_states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(roads, passable, seen) of the blockade and cleared items."""
        if self._roads is None:
            its = [it for it in self if it.topic in ("blockade", "cleared")]
            self._roads = (
                np.fromiter((it.subject for it in its), np.int64, len(its)),
                np.fromiter((it.topic == "cleared" for it in its), bool, len(its)),
                np.fromiter((it.seen for it in its), float, len(its)),
            )
        return self._roads

    def fires(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(buildings, fieryness, seen) of the fire items."""
        if self._fires is None:
            its = [it for it in self if it.topic == "fire"]
            self._fires = (
                np.fromiter((it.subject for it in its), np.int64, len(its)),
                np.fromiter((int(it.value) for it in its), np.int8, len(its)),
                np.fromiter((it.seen for it in its), float, len(its)),
            )
        return self._fires

    def cleared(self) -> frozenset[int]:
        """The roads the message says are open."""
        if self._cleared is None:
            roads, ok, _ = self.road_states()
            self._cleared = frozenset(roads[ok].tolist())
        return self._cleared

    def others(self) -> list[Item]:
        """The items that are neither road states nor fires (each receiver reads them one by one)."""
        if self._others is None:
            self._others = [it for it in self if it.topic not in ("blockade", "cleared", "fire")]
        return self._others

    def roads_named_blocked(self) -> list[tuple[int, float]]:
        """(road, seen) of the clear requests and locked reports: the roads their senders stand
        blocked behind (what a civilian, who only routes, takes from them)."""
        if self._named_blocked is None:
            self._named_blocked = [(it.subject, it.seen) for it in self if it.topic in ("clear_request", "locked")]
        return self._named_blocked

    def blockade_reports(self) -> int:
        """How many items report a blockade (a police counts them: BELBIC's Cr)."""
        if self._reports is None:
            self._reports = sum(1 for it in self if it.topic in ("blockade", "clear_request", "locked"))
        return self._reports


def message_size(items: Sequence[Item]) -> int:
    return HEADER_BYTES + ITEM_BYTES * len(items)


def _near_plain(xy: np.ndarray, sender: int, range_m: float) -> list[int]:
    """Who is within ``range_m`` of the sender, measured one by one (``in_earshot`` for all):
    √(dx² + dy²), the float operations of ``np.linalg.norm`` along a row, without its overhead."""
    d = xy - xy[sender]
    dx, dy = d[:, 0], d[:, 1]
    return np.flatnonzero(np.sqrt(dx * dx + dy * dy) <= range_m).tolist()


def in_earshot(xy: np.ndarray, range_m: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Who is within ``range_m`` of whom, for everyone at once: ``(range_m, start, index)``, the
    humans near ``h`` (itself too) being ``index[start[h]:start[h + 1]]`` in index order.

    A k-d tree proposes the pairs (with a margin); the distance as ``np.linalg.norm`` computes
    it, √(dx² + dy²) with the same float operations, decides, so the same people hear as when
    each shout measures its own distances. One pass costs about what a few shouts' queries
    do, and a cycle has hundreds of shouts in a big city."""
    n = len(xy)
    reach = range_m * (1 + 1e-9) + 1e-6
    pairs = cKDTree(xy).query_pairs(reach, output_type="ndarray")
    d = xy[pairs[:, 1]] - xy[pairs[:, 0]]
    pairs = pairs[np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) <= range_m]
    me = np.arange(n)
    rows = np.concatenate([pairs[:, 0], pairs[:, 1], me])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0], me])
    order = np.argsort(rows * n + cols)  # each (row, col) once: the order of a lexsort, at a quarter of its cost
    start = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=start[1:])
    return range_m, start, cols[order]


class Comms:
    """The channels of one run. ``deliver(receivers, packet, time)`` is the engine's callback,
    once per message with everyone who heard it."""

    def __init__(
        self,
        env,
        scenario_comms,
        dt: float,
        rng: np.random.Generator,
        emit: Callable[[Message], None],
        deliver: Callable[[list[int], Packet, float], None],
        positions: Callable[[], np.ndarray],
        agents: Callable[[], np.ndarray],
        positions_key: Callable[[], Hashable] | None = None,
    ) -> None:
        self.env = env
        self.cfg = scenario_comms
        self.dt = dt
        self.rng = rng
        self.emit = emit
        self.deliver = deliver
        self.positions = positions  # (H, 2) current xy of every human
        self.agents = agents  # human indices of the agents that listen to the radio
        # positions change only when this key does (the time, and the people who jumped): many
        # shouts at one instant share one array and, from the second on, one k-d tree
        self.positions_key = positions_key
        self._where_key: Hashable = None
        self._where: tuple[np.ndarray, tuple | None, int] | None = None
        self._near: dict[
            tuple[float, float, float], list[int]
        ] = {}  # point, range → who is in range of it, this instant
        self.up = {"radio": True, "voice": True}
        self._radio_cycle = -1
        self._radio_used = 0
        self._voice_cycle: dict[int, int] = {}
        self._voice_count: dict[int, int] = {}
        self.dropout = {"radio": scenario_comms.radio.dropout, "voice": scenario_comms.voice.dropout}
        self.failure = scenario_comms.radio.failure
        self.budget = scenario_comms.radio.budget_bytes
        self.delivered = 0

    def set_up(self, channel: str, up: bool) -> None:
        self.up[channel] = up

    def _cycle(self) -> int:
        return int(self.env.now // self.dt)

    def _refuse(self, sender: int, channel: str, topic: str, size: int, status: str) -> bool:
        now = float(self.env.now)
        self.emit(Message(now, self._cycle(), sender, -1, channel, topic, size, now, status))
        return False

    def radio(self, sender: int, items: Sequence[Item], topic: str = "report") -> bool:
        """Broadcast to every agent; False when the message was refused at send."""
        size = message_size(items)
        if not self.up["radio"]:
            return self._refuse(sender, "radio", topic, size, "channel_down")
        cycle = self._cycle()
        if cycle != self._radio_cycle:
            self._radio_cycle, self._radio_used = cycle, 0
        if self._radio_used + size > self.budget:
            return self._refuse(sender, "radio", topic, size, "over_budget")
        self._radio_used += size
        if self.failure > 0 and self.rng.random() < self.failure:
            return self._refuse(sender, "radio", topic, size, "failed")
        receivers = [int(a) for a in self.agents() if a != sender]
        self._schedule(sender, "radio", topic, list(items), size, receivers, self.cfg.radio.delay_cycles)
        return True

    def voice(self, sender: int, items: Sequence[Item], topic: str = "report") -> bool:
        """Say it aloud: heard by every human within range at the time of sending."""
        cfg = self.cfg.voice
        items = list(items)[: max(0, (cfg.message_bytes - HEADER_BYTES) // ITEM_BYTES)]
        size = message_size(items)
        if not self.up["voice"]:
            return self._refuse(sender, "voice", topic, size, "channel_down")
        cycle = self._cycle()
        if self._voice_cycle.get(sender) != cycle:
            self._voice_cycle[sender], self._voice_count[sender] = cycle, 0
        if self._voice_count[sender] >= cfg.messages_per_cycle:
            return self._refuse(sender, "voice", topic, size, "over_budget")
        self._voice_count[sender] += 1
        receivers = [h for h in self.within(sender, cfg.range_m) if h != sender]
        if not receivers:
            return self._refuse(sender, "voice", topic, size, "no_receiver")
        self._schedule(sender, "voice", topic, items, size, receivers, cfg.delay_cycles)
        return True

    def within(self, sender: int, range_m: float) -> list[int]:
        """Humans within ``range_m`` of the sender now, in index order (the sender too; the list
        may be shared: do not change it)."""
        if self.positions_key is None:
            return _near_plain(self.positions(), sender, range_m)
        key = self.positions_key()
        if key != self._where_key or self._where is None:
            self._where_key, self._where = key, (self.positions(), None, 0)
            self._near = {}
        xy, hearers, uses = self._where
        x, y = xy[sender].tolist()
        near = self._near.get((x, y, range_m))  # people standing together (a crowd at a blockade) hear alike
        if near is not None:
            return near
        if hearers is None and uses >= 1:  # a second shout at this instant: who hears whom, for all
            hearers = in_earshot(xy, range_m)
        self._where = (xy, hearers, uses + 1)
        if hearers is None or hearers[0] != range_m:
            near = _near_plain(xy, sender, range_m)
        else:
            _, start, index = hearers
            near = index[start[sender] : start[sender + 1]].tolist()
        self._near[(x, y, range_m)] = near
        return near

    def _schedule(self, sender, channel, topic, items, size, receivers, delay_cycles) -> None:
        sent = float(self.env.now)
        items = Packet(items)
        timeout = self.env.timeout(delay_cycles * self.dt)
        timeout.callbacks.append(lambda _e: self._arrive(sender, channel, topic, items, size, receivers, sent))

    def _arrive(self, sender, channel, topic, items, size, receivers, sent) -> None:
        now = float(self.env.now)
        p = self.dropout[channel]
        if p > 0:  # one draw per receiver, in order: the stream of one ``random()`` call each
            heard = [r for r, u in zip(receivers, self.rng.random(len(receivers)).tolist(), strict=True) if not u < p]
        else:
            heard = receivers
        self.deliver(heard, items, now)
        self.delivered += 1
        self.emit(
            Message(
                now,
                int(now // self.dt),
                sender,
                -1,
                channel,
                topic,
                size,
                sent,
                "delivered",
                len(heard),
                len(receivers) - len(heard),
            )
        )
