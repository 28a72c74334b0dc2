"""Write a city in the RoboCup Rescue legacy binary format.

Used for round-trip tests and to hand a generated city to tools that read the 2006 format.
Coordinates and lengths are rounded to whole millimetres; ``blockades.lst`` is written in the
format's own road order (by integer midpoint x, ties in ``road.bin`` order).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rescue_des.city.legacy import blockades_order
from rescue_des.city.model import City


def _mm(v) -> np.ndarray:
    return np.rint(np.asarray(v, dtype=np.float64) * 1000.0).astype(np.int64)


def _write_records(
    path: Path, header: tuple[int, int, int], records: list[list[int]], size_counts_itself: bool
) -> None:
    ints: list[int] = [*header, len(records)]
    for rec in records:
        ints.append(4 * (len(rec) + (1 if size_counts_itself else 0)))
        ints.extend(rec)
    path.write_bytes(np.asarray(ints, dtype="<i4").tobytes())


def write_legacy(city: City, folder: str | Path, first_id: int = 1000) -> dict[str, np.ndarray]:
    """Write node.bin, road.bin, building.bin, gisini.txt (and blockades.lst); return the ids used."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    n, r, b = city.n_nodes, city.n_roads, city.n_buildings
    node_ids = np.arange(first_id, first_id + n)
    road_ids = np.arange(first_id + n, first_id + n + r)
    building_ids = np.arange(first_id + n + r, first_id + n + r + b)
    xy = _mm(city.node_xy)

    incident: list[list[int]] = [[] for _ in range(n)]
    for k in range(r):
        incident[city.road_head[k]].append(int(road_ids[k]))
        incident[city.road_tail[k]].append(int(road_ids[k]))
    for k in range(b):
        incident[city.building_entrance[k]].append(int(building_ids[k]))
    nodes = []
    for k in range(n):
        edges = incident[k]
        nodes.append(
            [
                int(node_ids[k]),
                int(xy[k, 0]),
                int(xy[k, 1]),
                len(edges),
                *edges,
                *([0] * (6 * len(edges) + 1)),
            ]
        )
    _write_records(folder / "node.bin", (5, 0, 0), nodes, size_counts_itself=True)

    length, width = _mm(city.road_length), _mm(city.road_width)
    # linesToHead, linesToTail: the map's own, else one lane each way
    lanes = city.road_lanes.tolist() if city.road_lanes is not None else [[1, 1]] * r
    roads = [
        [
            int(road_ids[k]),
            int(node_ids[city.road_head[k]]),
            int(node_ids[city.road_tail[k]]),
            int(length[k]),
            0,
            0,
            0,
            0,
            0,
            int(width[k]),
            0,
            0,
            0,
            *lanes[k],
            0,
        ]
        for k in range(r)
    ]
    _write_records(folder / "road.bin", (5, 0, 0), roads, size_counts_itself=False)

    bxy = _mm(city.building_xy)
    buildings = []
    for k in range(b):
        apex = _mm(city.building_footprint[k]).reshape(-1).tolist()
        buildings.append(
            [
                int(building_ids[k]),
                int(bxy[k, 0]),
                int(bxy[k, 1]),
                int(city.building_floors[k]),
                0,
                0,
                0,
                0,
                1,
                int(node_ids[city.building_entrance[k]]),
                0,
                0,
                0,
                int(city.building_material[k]),
                len(apex) // 2,
                *apex,
            ]
        )
    _write_records(folder / "building.bin", (0, 0, 0), buildings, size_counts_itself=False)

    pop = city.population
    lines = ["# Motionless Objects"]
    for kind, group in (
        ("FireStation", city.fire_stations),
        ("PoliceOffice", city.police_offices),
        ("AmbulanceCenter", city.ambulance_centres),
        ("Refuge", city.refuges),
    ):
        lines += [f"{kind}={building_ids[i]}" for i in group]
    lines.append("# Moving Objects")
    lines += [f"Civilian={building_ids[i]}" for i in pop.civilians]
    for kind, group in (
        ("FireBrigade", pop.fire_brigades),
        ("PoliceForce", pop.police_forces),
        ("AmbulanceTeam", pop.ambulance_teams),
    ):
        lines += [f"{kind}={node_ids[i]}" for i in group]
    lines.append("# Fires")
    lines += [f"FirePoint={building_ids[i]}" for i in pop.fire_points]
    (folder / "gisini.txt").write_text("\n".join(lines) + "\n", encoding="latin-1")

    if city.initial_block_width is not None:
        order = blockades_order(xy[city.road_head, 0], xy[city.road_tail, 0])
        block = _mm(city.initial_block_width)[order]
        (folder / "blockades.lst").write_text("\n".join(str(int(v)) for v in block) + "\n", encoding="latin-1")
    return {"node_ids": node_ids, "road_ids": road_ids, "building_ids": building_ids}
