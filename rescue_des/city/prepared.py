"""A city made ready to simulate: its paths, routing graph and police partitions, computed once."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from rescue_des.city.model import City
from rescue_des.city.partition import assigned_count, partition_paths, path_midpoints
from rescue_des.city.paths import Paths, build_paths
from rescue_des.city.routing import RoadGraph, road_graph

if TYPE_CHECKING:
    import networkx as nx


@dataclass(frozen=True)
class PreparedCity:
    city: City
    paths: Paths
    graph: RoadGraph
    path_mid: np.ndarray  # (P, 2) metres
    path_partition: np.ndarray  # (P,) partition label of each path
    police_partition: np.ndarray  # (n_police,) label of each police's territory, -1 for free police
    _memo: dict[Hashable, Any] = field(default_factory=dict, repr=False, compare=False)

    def memo(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """What ``build`` makes of this city, made once per ``key`` and kept: the tables a run
        derives from the map alone (fire view factors, sight, refuge distances) cost a big
        city's run a tenth of its time, and a landscape runs the same city hundreds of times.
        Callers only read what they get."""
        if key not in self._memo:
            self._memo[key] = build()
        return self._memo[key]

    @property
    def n_partitions(self) -> int:
        return int(self.path_partition.max()) + 1 if len(self.path_partition) else 0

    def refuge_distances(self) -> tuple[np.ndarray, np.ndarray]:
        """The refuges' entrance nodes (ascending) and the route length from each to every node on
        the open map (inf where cut off): what civilians walk toward and the police's refuge
        feature measure, one Dijkstra per entrance, made once per city."""

        def build() -> tuple[np.ndarray, np.ndarray]:
            nodes = np.unique(self.city.building_entrance[self.city.refuges]).astype(np.int64)
            if len(nodes) == 0:
                return nodes, np.zeros((0, self.city.n_nodes))
            return nodes, self.graph.distances(nodes).reshape(len(nodes), -1)

        return self.memo(("refuge_distances",), build)

    def to_networkx(self) -> nx.MultiGraph:
        """The road graph with these paths and the map's own blockades (``city.graph_export``)."""
        from rescue_des.city.graph_export import to_networkx

        return to_networkx(self.city, self.paths)


def prepare_city(city: City, free_police: int, seed: int) -> PreparedCity:
    """Paths and partitions; the partition seed is the city's, so every run of a map shares them."""
    paths = build_paths(city.n_nodes, city.road_head, city.road_tail)
    mid = path_midpoints(paths, city.road_mid)
    n_police = len(city.population.police_forces)
    k = assigned_count(n_police, free_police)
    labels = partition_paths(mid, k, np.random.default_rng(seed))
    police = np.full(n_police, -1, np.int64)
    police[:k] = np.arange(k)
    return PreparedCity(city, paths, road_graph(city), mid, labels, police)
