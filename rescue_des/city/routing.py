"""Shortest routes on the road graph with scipy's csgraph (integer-indexed, ~8× faster than networkx).

Each agent routes on its own belief: the caller passes the roads it believes blocked, and
those edges are left out of the graph for that query. Parallel roads between the same two
nodes keep the shortest open one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


@dataclass(frozen=True)
class RoadGraph:
    n_nodes: int
    head: np.ndarray
    tail: np.ndarray
    length: np.ndarray

    def _matrix(self, blocked: np.ndarray | None) -> tuple[csr_matrix, dict[tuple[int, int], int]]:
        open_roads = np.arange(len(self.head)) if blocked is None else np.flatnonzero(~blocked)
        # shortest road per unordered node pair: sort by length, keep the first of each pair
        order = open_roads[np.argsort(self.length[open_roads], kind="stable")]
        a = np.minimum(self.head[order], self.tail[order])
        b = np.maximum(self.head[order], self.tail[order])
        _, first = np.unique(a * self.n_nodes + b, return_index=True)
        keep = order[first]
        keep = keep[self.head[keep] != self.tail[keep]]
        rows = np.concatenate([self.head[keep], self.tail[keep]])
        cols = np.concatenate([self.tail[keep], self.head[keep]])
        w = np.concatenate([self.length[keep], self.length[keep]])
        w = np.maximum(w, 1e-6)  # csgraph treats explicit zeros as missing edges
        m = csr_matrix((w, (rows, cols)), shape=(self.n_nodes, self.n_nodes))
        edge_road = {}
        for r in keep:
            edge_road[(int(self.head[r]), int(self.tail[r]))] = int(r)
            edge_road[(int(self.tail[r]), int(self.head[r]))] = int(r)
        return m, edge_road

    def distances(self, sources: np.ndarray | int, blocked: np.ndarray | None = None) -> np.ndarray:
        """Route lengths (m) from each source node to every node; inf where unreachable."""
        m, _ = self._matrix(blocked)
        return dijkstra(m, directed=False, indices=sources)

    def route(self, source: int, target: int, blocked: np.ndarray | None = None) -> list[int] | None:
        """Road indices from source to target in travel order, [] when equal, None when unreachable."""
        if source == target:
            return []
        m, edge_road = self._matrix(blocked)
        dist, pred = dijkstra(m, directed=False, indices=source, return_predecessors=True)
        if not np.isfinite(dist[target]):
            return None
        roads: list[int] = []
        node = target
        while node != source:
            prev = int(pred[node])
            roads.append(edge_road[(prev, node)])
            node = prev
        roads.reverse()
        return roads


def road_graph(city) -> RoadGraph:
    return RoadGraph(city.n_nodes, city.road_head, city.road_tail, city.road_length)
