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
    _read_only: bool = field(default=False, repr=False, compare=False)

    def memo(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """What ``build`` makes of this city, made once per ``key`` and kept: the tables a run
        derives from the map alone (fire view factors, sight, refuge distances) cost a big
        city's run a tenth of its time, and a landscape runs the same city hundreds of times.
        Callers only read what they get (read-only arrays once ``make_read_only`` was called).
        The keys hold every scenario value a table depends on; the tables stay as long as the
        prepared city does (one per sight range asked, for instance)."""
        if key not in self._memo:
            value = build()
            if self._read_only:
                read_only(value)
            self._memo[key] = value
        return self._memo[key]

    def kept(self, key: Hashable) -> Any:
        """What ``memo`` keeps under ``key``, or None when nothing was made for it yet (a
        question that must not build the table: ``city.cache`` asks what a city was made for)."""
        return self._memo.get(key)

    def make_read_only(self) -> None:
        """Every array this prepared city holds, and every table it memoises from now on, cannot
        be written: a city shared by many runs (``city.cache``) that one run tried to change
        raises instead of changing the next run."""
        object.__setattr__(self, "_read_only", True)
        read_only(self)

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


def read_only(obj: Any, _seen: set[int] | None = None) -> None:
    """Make every numpy array reachable from ``obj`` read-only: arrays, and what dicts, lists,
    tuples and objects (dataclasses, sparse matrices) hold."""
    seen = set() if _seen is None else _seen
    if id(obj) in seen or obj is None or isinstance(obj, str | bytes | int | float | bool | type):
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        obj.setflags(write=False)
        return
    if isinstance(obj, dict):
        items = obj.values()
    elif isinstance(obj, list | tuple | set | frozenset):
        items = obj
    elif hasattr(obj, "__dict__"):
        items = vars(obj).values()
    else:
        return
    for item in list(items):
        read_only(item, seen)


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
