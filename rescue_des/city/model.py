"""The city as arrays: nodes, roads, buildings and who starts where.

Every length is in metres and every index is a position in these arrays (the source maps'
own ids are kept in ``*_ids`` only for messages and round trips). A ``City`` is immutable
after loading; the simulation keeps its changing state elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import networkx as nx


def building_at_node(node: int, entrance: np.ndarray, building_xy: np.ndarray, node_xy: np.ndarray) -> int:
    """The building a civilian placed on a node (or a road, or a GML road area) goes into, since
    civilians here live in buildings: the first whose entrance is that node, else the nearest."""
    at = np.flatnonzero(entrance == node)
    if len(at):
        return int(at[0])
    return int(np.argmin(np.linalg.norm(building_xy - node_xy[node], axis=1)))


def material_of_code(code) -> np.ndarray:
    """A map's building code as a material: 0 wood, 1 steel, anything else concrete (RCRS's fire
    simulator reads the codes so; its GIS clips GML codes to at most 2, negatives stay)."""
    code = np.asarray(code, dtype=np.int64)
    return np.where(code == 0, 0, np.where(code == 1, 1, 2)).astype(np.int64)


@dataclass(frozen=True)
class Population:
    """Where people, responders and fires start.

    Civilians start in buildings; agents start on nodes of the road graph (a legacy map
    puts them on nodes, a GML map in areas which the loader resolves to nodes).
    """

    civilians: np.ndarray  # building index of each civilian
    fire_brigades: np.ndarray  # node index of each fire brigade
    police_forces: np.ndarray  # node index of each police force
    ambulance_teams: np.ndarray  # node index of each ambulance team
    fire_points: np.ndarray  # building indices burning at cycle 1

    @staticmethod
    def empty() -> Population:
        z = np.zeros(0, dtype=np.int64)
        return Population(z, z, z, z, z)


@dataclass(frozen=True)
class City:
    """A road graph with buildings beside it."""

    name: str
    node_xy: np.ndarray  # (N, 2) metres
    road_head: np.ndarray  # (R,) node index
    road_tail: np.ndarray  # (R,) node index
    road_length: np.ndarray  # (R,) metres
    road_width: np.ndarray  # (R,) metres
    building_xy: np.ndarray  # (B, 2) metres, a representative point
    building_footprint: tuple[np.ndarray, ...]  # B polygons, each (k, 2) metres
    building_floors: np.ndarray  # (B,) int
    building_material: np.ndarray  # (B,) int 0 wood / 1 steel / 2 concrete
    building_entrance: np.ndarray  # (B,) node index
    refuges: np.ndarray  # building indices
    fire_stations: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    police_offices: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    ambulance_centres: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    hydrants: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # road indices
    refuge_beds: np.ndarray | None = None  # (len(refuges),) capacity, -1 = unlimited
    population: Population = field(default_factory=Population.empty)
    initial_block_width: np.ndarray | None = None  # (R,) metres, from blockades.lst
    road_lanes: np.ndarray | None = None  # (R, 2) lanes toward head and tail (legacy road.bin)
    aftershocks: tuple[tuple[int, float], ...] = ()  # (cycle, RCRS intensity) from a GML scenario.xml
    node_ids: np.ndarray | None = None
    road_ids: np.ndarray | None = None
    building_ids: np.ndarray | None = None

    @property
    def n_nodes(self) -> int:
        return len(self.node_xy)

    @property
    def n_roads(self) -> int:
        return len(self.road_head)

    @property
    def n_buildings(self) -> int:
        return len(self.building_floors)

    @property
    def building_ground_area(self) -> np.ndarray:
        """Footprint area (shoelace), m²."""
        return _cached(self, "_ground_area", lambda: np.array([polygon_area(p) for p in self.building_footprint]))

    @property
    def building_total_area(self) -> np.ndarray:
        return self.building_ground_area * np.maximum(self.building_floors, 1)

    @property
    def building_perimeter(self) -> np.ndarray:
        return _cached(self, "_perimeter", lambda: np.array([polygon_perimeter(p) for p in self.building_footprint]))

    @property
    def road_mid(self) -> np.ndarray:
        return 0.5 * (self.node_xy[self.road_head] + self.node_xy[self.road_tail])

    def to_networkx(self) -> nx.MultiGraph:
        """The road graph with the map's own blockades, for your own analysis (``city.graph_export``)."""
        from rescue_des.city.graph_export import to_networkx  # networkx loads only when asked for

        return to_networkx(self)

    def special_buildings(self) -> np.ndarray:
        """Refuges and centres: the buildings that do not burn (docs/model.md, City)."""
        mask = np.zeros(self.n_buildings, dtype=bool)
        for group in (self.refuges, self.fire_stations, self.police_offices, self.ambulance_centres):
            mask[group] = True
        return mask

    def extent(self) -> tuple[float, float]:
        pts = [self.node_xy]
        if self.n_buildings:
            pts.append(np.concatenate(self.building_footprint))
        allp = np.concatenate(pts)
        span = allp.max(axis=0) - allp.min(axis=0)
        return float(span[0]), float(span[1])


def _cached(obj: object, name: str, make):
    """A value derived from an immutable city, made once; an array comes back read-only (it is
    shared by every caller, and every run of a kept city)."""
    cache = obj.__dict__.setdefault("_cache", {})
    if name not in cache:
        value = make()
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
        cache[name] = value
    return cache[name]


def polygon_area(poly: np.ndarray) -> float:
    """Shoelace area of a polygon; a closing vertex equal to the first is harmless."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def polygon_perimeter(poly: np.ndarray) -> float:
    if len(poly) < 2:
        return 0.0
    return float(np.linalg.norm(poly - np.roll(poly, -1, axis=0), axis=1).sum())
