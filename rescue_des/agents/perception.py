"""What can be seen from each node, precomputed once: agents look from the node they stand on.

An agent sees what lies within 30 m (docs/model.md, Agents). Roads are seen when a point of the road is
within range (their incident roads always are); buildings when their representative point is
in range or their entrance is this node. Fires show from farther the longer they burn
(:func:`far_fires`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from rescue_des.city.model import City


@dataclass(frozen=True)
class Sight:
    road_offsets: np.ndarray
    road_list: np.ndarray
    building_offsets: np.ndarray
    building_list: np.ndarray

    def roads(self, node: int) -> np.ndarray:
        return self.road_list[self.road_offsets[node] : self.road_offsets[node + 1]]

    def buildings(self, node: int) -> np.ndarray:
        return self.building_list[self.building_offsets[node] : self.building_offsets[node + 1]]


def _csr(groups: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    offsets = np.zeros(len(groups) + 1, np.int64)
    offsets[1:] = np.cumsum([len(g) for g in groups])
    flat = np.concatenate(groups) if groups else np.zeros(0, np.int64)
    return offsets, flat.astype(np.int64)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(a + ab * t[:, None] - p, axis=1)


def build_sight(city: City, range_m: float = 30.0) -> Sight:
    xy = city.node_xy
    a, b = xy[city.road_head], xy[city.road_tail]
    half = 0.5 * np.linalg.norm(b - a, axis=1)
    mid_tree = cKDTree(0.5 * (a + b))
    roads_per_node: list[np.ndarray] = []
    reach = range_m + float(half.max()) if len(half) else range_m
    candidates = mid_tree.query_ball_point(xy, reach) if len(half) else [[] for _ in range(len(xy))]
    for node, cand in enumerate(candidates):
        cand = np.asarray(cand, dtype=np.int64)
        if len(cand):
            d = _segment_distance(np.broadcast_to(xy[node], (len(cand), 2)), a[cand], b[cand])
            cand = cand[d <= range_m]
        roads_per_node.append(np.sort(cand))
    b_tree = cKDTree(city.building_xy) if city.n_buildings else None
    by_entrance: list[list[int]] = [[] for _ in range(len(xy))]
    for k, e in enumerate(city.building_entrance):
        by_entrance[e].append(k)
    buildings_per_node = []
    for node in range(len(xy)):
        near = b_tree.query_ball_point(xy[node], range_m) if b_tree is not None else []
        buildings_per_node.append(np.unique(np.asarray(list(near) + by_entrance[node], dtype=np.int64)))
    ro, rl = _csr(roads_per_node)
    bo, bl = _csr(buildings_per_node)
    return Sight(ro, rl, bo, bl)


def far_fires(
    xy: np.ndarray,
    building_xy: np.ndarray,
    ignited: np.ndarray,
    ignition_cycle: np.ndarray,
    cycle: int,
    m_per_cycle: float,
) -> np.ndarray:
    """The ever-ignited buildings whose fire shows from ``xy``: RCRS legacy perception lets an
    agent see the fieryness of a building that caught fire ``Δt`` cycles ago from up to
    ``Δt × far-fire-distance`` (the smoke of an older fire rises higher), so a fresh fire is
    found by whoever passes near it and an old one by everyone."""
    if len(ignited) == 0 or m_per_cycle <= 0:
        return ignited[:0]
    reach = (cycle - ignition_cycle[ignited]) * m_per_cycle
    d2 = ((building_xy[ignited] - xy) ** 2).sum(axis=1)
    return ignited[d2 <= reach * reach]


class FarFires:
    """``far_fires`` for many lookers in one cycle: the ever-ignited buildings' points and squared
    reach are taken once per cycle (and again when a building catches fire), then each look is
    one distance pass. Same arithmetic as ``far_fires``, so the same buildings."""

    def __init__(self, building_xy: np.ndarray, m_per_cycle: float) -> None:
        self.building_xy = building_xy
        self.m_per_cycle = m_per_cycle
        self._for: tuple[int, np.ndarray] | None = None
        self._x = self._y = self._reach2 = np.zeros(0)

    def seen_from(self, xy: np.ndarray, ignited: np.ndarray, ignition_cycle: np.ndarray, cycle: int) -> np.ndarray:
        if len(ignited) == 0 or self.m_per_cycle <= 0:
            return ignited[:0]
        if self._for is None or self._for[0] != cycle or self._for[1] is not ignited:
            reach = (cycle - ignition_cycle[ignited]) * self.m_per_cycle
            points = self.building_xy[ignited]
            self._for, self._reach2 = (cycle, ignited), reach * reach
            self._x, self._y = np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1])
        # (x - x₀)² + (y - y₀)²: what ``far_fires``'s row sum of squares computes, bit for bit
        dx, dy = self._x - xy[0], self._y - xy[1]
        dx *= dx
        dy *= dy
        dx += dy
        return ignited[dx <= self._reach2]
