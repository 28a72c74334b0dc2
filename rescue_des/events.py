"""Typed events: everything that changes in a run, as frozen dataclasses.

The engine emits them on a bus; sinks (summary, Rerun, MCAP) observe. ``digest`` folds the
stream into one hash so that determinism can be tested event for event. ``time`` is the
simulated time in seconds, ``cycle`` the cycle it falls in.
"""

from __future__ import annotations

import functools
import hashlib
import operator
from collections.abc import Callable
from dataclasses import dataclass, field, fields

import numpy as np


@dataclass(frozen=True)
class Event:
    time: float
    cycle: int

    @property
    def kind(self) -> str:
        return type(self).__name__

    def to_dict(self) -> dict:
        """JSON-ready fields (arrays become lists)."""
        out = {"kind": self.kind}
        for name in _field_names(type(self)):
            out[name] = _plain(getattr(self, name))
        return out


@functools.cache
def _field_names(cls: type) -> tuple[str, ...]:
    """``dataclasses.fields`` rebuilds its tuple on every call; recordings ask once per event."""
    return tuple(f.name for f in fields(cls))


_SCALARS = frozenset({int, float, str, bool, type(None)})


def _plain(v):
    if type(v) in _SCALARS:  # most fields: skip the isinstance chain
        return v
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    return v


@dataclass(frozen=True)
class Earthquake(Event):
    intensity: float
    damaged_buildings: int
    blocked_roads: int
    buried_humans: int
    brokenness: np.ndarray = field(repr=False)  # (B,)


@dataclass(frozen=True)
class Aftershock(Event):
    intensity: float
    damaged_buildings: int
    new_blocked_roads: int


@dataclass(frozen=True)
class Ignition(Event):
    buildings: tuple[int, ...]
    cause: str  # "fire_point" | "random" | "script"


@dataclass(frozen=True)
class CycleState(Event):
    """The per-cycle state of the many: what the recordings draw as arrays."""

    fieryness: np.ndarray = field(repr=False)  # (B,) int8
    temperature: np.ndarray = field(repr=False)  # (B,) float32
    block_width: np.ndarray = field(repr=False)  # (R,) metres
    human_xy: np.ndarray = field(repr=False)  # (H, 2) metres
    human_hp: np.ndarray = field(repr=False)  # (H,)
    human_buried: np.ndarray = field(repr=False)  # (H,) buriedness


@dataclass(frozen=True)
class ScoreSample(Event):
    score: float
    score_rsl21: float
    humans_alive: int
    civilians_alive: int
    hp_ratio: float
    building_ratio: float
    burning_buildings: int
    burnt_buildings: int
    blocked_roads: int


@dataclass(frozen=True)
class HumanDied(Event):
    human: int
    kind_of_human: str
    cause: str


@dataclass(frozen=True)
class ScriptFired(Event):
    action: str
    detail: dict


@dataclass(frozen=True)
class RoadCleared(Event):
    agent: int
    road: int
    cleared_m2: float
    remaining_m2: float


@dataclass(frozen=True)
class Decision(Event):
    """A police's choice: the top candidates with their eight features and values."""

    agent: int
    police_index: int
    chosen_path: int
    value: float
    alpha: tuple[float, ...]
    candidates: tuple[int, ...]
    features: tuple[tuple[float, ...], ...]
    values: tuple[float, ...]
    reason: str


@dataclass(frozen=True)
class CoefficientUpdate(Event):
    agent: int
    police_index: int
    method: str
    alpha_before: tuple[float, ...]
    alpha_after: tuple[float, ...]
    signals: dict


@dataclass(frozen=True)
class Message(Event):
    """One message on a channel, emitted when its fate is known (delivery, or refusal at send)."""

    sender: int
    receiver: int  # -1 for a broadcast to every agent the channel reaches
    channel: str  # "radio" | "voice"
    topic: str  # what the items are: "report", "clear_request", "help", ...
    size: int  # bytes
    sent: float  # simulated seconds at which it was sent (``time`` is when it arrived)
    status: str  # "delivered" | "failed" | "over_budget" | "channel_down" | "no_receiver"
    receivers: int = 0  # how many heard it
    lost: int = 0  # receivers in reach that missed it (dropout)


@dataclass(frozen=True)
class AgentAction(Event):
    agent: int
    action: str  # "move" | "extinguish" | "refill" | "rescue" | "load" | "unload" | "locked" | ...
    target: int
    detail: str = ""


Sink = Callable[[Event], None]


class EventBus:
    """Fans events out to sinks and counts them by kind; the model only ever calls ``emit``."""

    def __init__(self) -> None:
        self.sinks: list[Sink] = []
        self.counts: dict[str, int] = {}
        self._hash = hashlib.blake2b(digest_size=16)

    def subscribe(self, sink: Sink) -> None:
        self.sinks.append(sink)

    def emit(self, event: Event) -> None:
        self.counts[event.kind] = self.counts.get(event.kind, 0) + 1
        _fold(self._hash, event)
        for sink in self.sinks:
            sink(event)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def digest(self) -> str:
        return self._hash.hexdigest()


@functools.cache
def _getter(cls: type) -> operator.attrgetter:
    """One C-level call that reads every field of an event class, in order (a tuple: every
    event has at least ``time`` and ``cycle``)."""
    return operator.attrgetter(*_field_names(cls))


def _fold(h, event: Event) -> None:
    """Hash the event's kind and fields in order: the repr of each value, the bytes of each
    array. One ``update`` of their concatenation is the same digest as one per field (the hash
    is of the byte stream) and costs less; events of plain scalars (nearly all) are joined in
    C calls only."""
    kind = type(event).__name__
    values = _getter(type(event))(event)
    if _SCALARS.issuperset(map(type, values)):
        h.update((kind + "".join(map(repr, values))).encode())
        return
    parts = [kind]
    for v in values:
        parts.append(v if isinstance(v, np.ndarray) else repr(_plain(v)))
    if not any(isinstance(p, np.ndarray) for p in parts):
        h.update("".join(parts).encode())
        return
    h.update(b"".join(np.ascontiguousarray(p).tobytes() if isinstance(p, np.ndarray) else p.encode() for p in parts))
