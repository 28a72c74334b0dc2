"""The figures of ``rescue-des map info``: one dict with exactly the keys users script against."""

from __future__ import annotations

import numpy as np

from rescue_des.city.prepared import PreparedCity

INFO_KEYS = (
    "nodes",
    "roads",
    "buildings",
    "paths",
    "refuges",
    "civilians",
    "fire_brigades",
    "police_forces",
    "ambulance_teams",
    "fire_points",
    "blocked_roads",
    "building_area_m2",
    "extent_m",
    "aftershocks",
)


def map_info(
    prepared: PreparedCity, block_width: np.ndarray | None, passage_width: float = 2.0, lanes: np.ndarray | None = None
) -> dict:
    """``blocked_roads`` counts impassable roads (by the scenario's passage rule, as ``run``
    counts them); ``building_area_m2`` is the total floor area (ground × floors)."""
    from rescue_des.hazards.collapse import passable

    city = prepared.city
    pop = city.population
    blocked = (
        0
        if block_width is None
        else int(np.count_nonzero(~passable(city.road_width, block_width, passage_width, lanes)))
    )
    w, h = city.extent()
    return {
        "nodes": city.n_nodes,
        "roads": city.n_roads,
        "buildings": city.n_buildings,
        "paths": prepared.paths.n_paths,
        "refuges": len(city.refuges),
        "civilians": len(pop.civilians),
        "fire_brigades": len(pop.fire_brigades),
        "police_forces": len(pop.police_forces),
        "ambulance_teams": len(pop.ambulance_teams),
        "fire_points": len(pop.fire_points),
        "blocked_roads": blocked,
        "building_area_m2": round(float(city.building_total_area.sum()), 1),
        "extent_m": [round(w, 1), round(h, 1)],
        "aftershocks": len(city.aftershocks),  # the map's own (a GML scenario.xml's), by cycle
    }
