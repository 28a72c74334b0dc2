"""The city as a networkx graph, for your own analysis (the engine itself routes with scipy's csgraph).

Nodes are the road graph's node indices, with ``x`` and ``y`` in metres. Each road is one edge,
keyed by its road index, with ``length`` and ``width`` (metres), ``block`` (the block width now,
metres: 0 where the road is clear) and ``path`` (the path it belongs to, as in
``PreparedCity.paths``); on legacy maps also ``lanes_to_head`` and ``lanes_to_tail`` (``road.bin``'s
lanes, which ``[disaster] passage = "lanes"`` reads). It is a ``MultiGraph``: the map formats allow two roads between the
same two nodes (routing takes the shorter open one), and a plain ``Graph`` would keep only one
of them. None of the sample maps has any; ``nx.Graph(g)`` merges them if you want.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from rescue_des.city.model import City
from rescue_des.city.paths import Paths, build_paths


def _lanes(lanes: list[list[int]] | None, road: int) -> dict[str, int]:
    """The road's lanes each way where the map records them (legacy maps)."""
    return {} if lanes is None else {"lanes_to_head": lanes[road][0], "lanes_to_tail": lanes[road][1]}


def to_networkx(city: City, paths: Paths | None = None, block: np.ndarray | None = None) -> nx.MultiGraph:
    """``city`` as a MultiGraph; ``block`` (R,) defaults to the map's own blockades (none: 0).

    ``paths`` defaults to ``build_paths`` of the city, the same paths a ``PreparedCity`` has.
    """
    if paths is None:
        paths = build_paths(city.n_nodes, city.road_head, city.road_tail)
    if block is None:
        block = city.initial_block_width if city.initial_block_width is not None else np.zeros(city.n_roads)
    block = np.asarray(block, dtype=float)
    if block.shape != (city.n_roads,):
        raise ValueError(f"block has shape {block.shape}; expected one width per road, ({city.n_roads},)")
    g = nx.MultiGraph(name=city.name)
    g.add_nodes_from((n, {"x": x, "y": y}) for n, (x, y) in enumerate(city.node_xy.tolist()))
    lanes = city.road_lanes.tolist() if city.road_lanes is not None else None
    g.add_edges_from(
        (a, b, r, {"length": ln, "width": w, "block": bw, "path": p, **_lanes(lanes, r)})
        for r, (a, b, ln, w, bw, p) in enumerate(
            zip(
                city.road_head.tolist(),
                city.road_tail.tolist(),
                city.road_length.tolist(),
                city.road_width.tolist(),
                block.tolist(),
                paths.road_path.tolist(),
                strict=True,
            )
        )
    )
    return g
