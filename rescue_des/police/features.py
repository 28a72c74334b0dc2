"""The eight path characteristics c_ik of both papers, from a police's belief, each in [0, 10].

Nearness counts high: a distance d becomes 10 · (1 − min(d, D)/D) with D the map's diagonal.
A count n (locked or buried agents, civilians, requests) becomes 10 · (1 − 0.5ⁿ): one gives 5,
two 7.5, three 8.75 — monotone, bounded, and independent of the other candidates, so a value
means the same thing in every decision (the PRL paper asks that every Pₖ be normalised alike).

A locked agent counts on the path of the road it reported blocking it; a buried person on
every path that touches its building's entrance node. Agents start on the road graph's nodes
(one that a map starts inside a building starts at its entrance), outside the buildings whose
collapse buries people, and police are never locked (they clear their way): so the police
feature, buried or locked police, is 0 on every path. It stays, as both papers list it.
"""

from __future__ import annotations

from collections.abc import Container, Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rescue_des.city.prepared import PreparedCity
from rescue_des.world import AMBULANCE_TEAM, CIVILIAN, FIRE_BRIGADE, POLICE_FORCE

FEATURE_NAMES = (
    "self_distance",
    "refuge_distance",
    "fire_distance",
    "ambulances",
    "fire_brigades",
    "police",
    "civilians",
    "requests",
)
N_FEATURES = len(FEATURE_NAMES)
KIND_FEATURE = {AMBULANCE_TEAM: 3, FIRE_BRIGADE: 4, POLICE_FORCE: 5, CIVILIAN: 6}


class PathBelief(Protocol):
    """What the features read of a police's belief (``agents.belief.Belief`` is one): the police
    package knows the agents only through this, so it imports nothing of them."""

    locked: Mapping[int, tuple[int, int, float]]  # agent → (road it is locked on, its kind, when heard)
    buried: Mapping[int, tuple[int, float, float]]  # human → (building, buriedness, when heard)
    dead: Container[int]
    requests: Mapping[int, set[int]]  # road → who asked for it to be cleared

    def burning(self) -> np.ndarray: ...


@dataclass(frozen=True)
class PathGeometry:
    """What does not change during a run: midpoints, distance to refuges, node → paths."""

    mid: np.ndarray  # (P, 2)
    refuge_distance: np.ndarray  # (P,) route metres to the nearest refuge entrance
    node_paths_offsets: np.ndarray
    node_paths: np.ndarray
    diagonal: float

    def paths_at(self, node: int) -> np.ndarray:
        return self.node_paths[self.node_paths_offsets[node] : self.node_paths_offsets[node + 1]]


def path_geometry(prepared: PreparedCity) -> PathGeometry:
    city, paths = prepared.city, prepared.paths
    w, h = city.extent()
    diagonal = float(np.hypot(w, h)) or 1.0
    refuge_nodes, refuge_node_distance = prepared.refuge_distances()
    if len(refuge_nodes):
        d_nodes = refuge_node_distance.min(axis=0)
        d_nodes = np.where(np.isfinite(d_nodes), d_nodes, diagonal)
        road_d = np.minimum(d_nodes[city.road_head], d_nodes[city.road_tail])
        refuge_d = np.full(paths.n_paths, np.inf)
        np.minimum.at(refuge_d, paths.road_path, road_d)
    else:
        refuge_d = np.full(paths.n_paths, diagonal)
    per_node: list[set[int]] = [set() for _ in range(city.n_nodes)]
    for r in range(city.n_roads):
        p = int(paths.road_path[r])
        per_node[city.road_head[r]].add(p)
        per_node[city.road_tail[r]].add(p)
    offsets = np.zeros(city.n_nodes + 1, np.int64)
    offsets[1:] = np.cumsum([len(s) for s in per_node])
    flat = np.fromiter((p for s in per_node for p in sorted(s)), dtype=np.int64, count=int(offsets[-1]))
    return PathGeometry(prepared.path_mid, refuge_d, offsets, flat, diagonal)


def nearness(d: np.ndarray, diagonal: float) -> np.ndarray:
    return 10.0 * (1.0 - np.minimum(np.asarray(d, dtype=float), diagonal) / diagonal)


def saturating(n: np.ndarray) -> np.ndarray:
    return 10.0 * (1.0 - np.power(0.5, np.asarray(n, dtype=float)))


def path_counts(
    n_paths: int,
    belief: PathBelief,
    road_path: np.ndarray,
    geometry: PathGeometry,
    entrance: np.ndarray,
    kinds: np.ndarray,
) -> np.ndarray:
    """(P, 8) raw counts for the count features (columns 3–7); distance columns left at 0."""
    counts = np.zeros((n_paths, N_FEATURES))
    for agent, (road, kind, _t) in belief.locked.items():
        if 0 <= road < len(road_path) and kind in KIND_FEATURE and agent not in belief.dead:
            counts[road_path[road], KIND_FEATURE[kind]] += 1
    for human, (building, _b, _t) in belief.buried.items():
        if human in belief.dead or building < 0:
            continue
        col = KIND_FEATURE.get(int(kinds[human]))
        if col is not None:
            counts[geometry.paths_at(int(entrance[building])), col] += 1
    for road, who in belief.requests.items():
        if who:
            counts[road_path[road], 7] += len(who)
    return counts


def features(
    candidates: np.ndarray,
    police_xy: np.ndarray,
    belief: PathBelief,
    geometry: PathGeometry,
    counts: np.ndarray,
    building_xy: np.ndarray,
) -> np.ndarray:
    """(K, 8) characteristics of the candidate paths, each in [0, 10]."""
    mid = geometry.mid[candidates]
    out = np.zeros((len(candidates), N_FEATURES))
    out[:, 0] = nearness(np.linalg.norm(mid - police_xy, axis=1), geometry.diagonal)
    out[:, 1] = nearness(geometry.refuge_distance[candidates], geometry.diagonal)
    fires = belief.burning()
    if len(fires):
        fxy = building_xy[fires]
        d = np.sqrt(((mid[:, None, :] - fxy[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
        out[:, 2] = nearness(d, geometry.diagonal)
    out[:, 3:] = saturating(counts[candidates, 3:])
    return out
