"""Paths: the unit the police choose (docs/model.md, Paths and partitions).

A path is a maximal chain of roads whose interior nodes have degree 2 in the road graph
(degree counts roads only, not building entrances). A ring of degree-2 nodes with no
junction is one path. Parallel roads between the same two junctions are separate paths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Paths:
    """Roads grouped into paths: ``road_path[r]`` is the path of road r; ``members`` lists roads per path."""

    road_path: np.ndarray  # (R,) path index of each road
    offsets: np.ndarray  # (P+1,) CSR offsets into ``roads``
    roads: np.ndarray  # road indices grouped by path, in chain order

    @property
    def n_paths(self) -> int:
        return len(self.offsets) - 1

    def members(self, p: int) -> np.ndarray:
        return self.roads[self.offsets[p] : self.offsets[p + 1]]

    def any_over_roads(self, mask: np.ndarray) -> np.ndarray:
        return np.bincount(self.road_path, weights=mask.astype(np.float64), minlength=self.n_paths) > 0


def node_degree(n_nodes: int, head: np.ndarray, tail: np.ndarray) -> np.ndarray:
    return np.bincount(head, minlength=n_nodes) + np.bincount(tail, minlength=n_nodes)


def build_paths(n_nodes: int, head: np.ndarray, tail: np.ndarray) -> Paths:
    n_roads = len(head)
    degree = node_degree(n_nodes, head, tail)
    incident: list[list[int]] = [[] for _ in range(n_nodes)]
    for r in range(n_roads):
        incident[head[r]].append(r)
        incident[tail[r]].append(r)

    road_path = np.full(n_roads, -1, np.int64)
    chains: list[list[int]] = []

    def extend(start_road: int, from_node: int, chain: list[int], path_id: int) -> None:
        node = from_node
        road = start_road
        while degree[node] == 2:
            nxt = incident[node][0] if incident[node][1] == road else incident[node][1]
            if road_path[nxt] != -1:
                break
            road_path[nxt] = path_id
            chain.append(nxt)
            node = tail[nxt] if head[nxt] == node else head[nxt]
            road = nxt

    for r in range(n_roads):
        if road_path[r] != -1:
            continue
        pid = len(chains)
        road_path[r] = pid
        forward: list[int] = []
        extend(r, int(tail[r]), forward, pid)
        backward: list[int] = []
        extend(r, int(head[r]), backward, pid)
        chains.append([*reversed(backward), r, *forward])

    offsets = np.zeros(len(chains) + 1, np.int64)
    offsets[1:] = np.cumsum([len(c) for c in chains])
    roads = np.fromiter((r for c in chains for r in c), dtype=np.int64, count=int(offsets[-1]))
    return Paths(road_path=road_path, offsets=offsets, roads=roads)
