"""A static picture of a city (matplotlib): roads by width, buildings, refuges, blockades, partitions."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from rescue_des.atomic import save_figure
from rescue_des.city.prepared import PreparedCity

MATERIAL_COLOURS = ("#c8a27a", "#9aa7b4", "#b9b3a8")


def render_city(
    prepared: PreparedCity,
    out: str | Path,
    block_width: np.ndarray | None = None,
    passage_width: float = 2.0,
    title: str | None = None,
    lanes: np.ndarray | None = None,
) -> Path:
    city = prepared.city
    out = Path(out)
    w, h = city.extent()
    aspect = h / w if w > 0 else 1.0
    fig, ax = plt.subplots(figsize=(12, max(4.0, 12 * aspect)), dpi=110)

    polys = [p for p in city.building_footprint]
    colours = [MATERIAL_COLOURS[int(m)] for m in city.building_material]
    ax.add_collection(PolyCollection(polys, facecolors=colours, edgecolors="#6b5b4b", linewidths=0.2, zorder=1))
    refuge_polys = [city.building_footprint[i] for i in city.refuges]
    if refuge_polys:
        ax.add_collection(PolyCollection(refuge_polys, facecolors="#2ca02c", edgecolors="k", linewidths=0.6, zorder=2))

    segs = np.stack([city.node_xy[city.road_head], city.node_xy[city.road_tail]], axis=1)
    n_part = max(prepared.n_partitions, 1)
    cmap = plt.get_cmap("tab10" if n_part <= 10 else "tab20")
    label = prepared.path_partition[prepared.paths.road_path]
    road_colours = [cmap(int(lbl) % cmap.N) if lbl >= 0 else (0.4, 0.4, 0.4, 1) for lbl in label]
    widths = 0.4 + 2.2 * city.road_width / max(float(city.road_width.max()), 1e-9)
    ax.add_collection(LineCollection(segs, colors=road_colours, linewidths=widths, zorder=3, alpha=0.9))

    handles = [
        Patch(facecolor=MATERIAL_COLOURS[0], label="building (wood)"),
        Patch(facecolor=MATERIAL_COLOURS[1], label="building (steel)"),
        Patch(facecolor=MATERIAL_COLOURS[2], label="building (concrete)"),
        Patch(facecolor="#2ca02c", edgecolor="k", label=f"refuge ({len(city.refuges)})"),
        Line2D([], [], color=cmap(0), lw=2, label=f"road, colour = police partition ({prepared.n_partitions})"),
    ]
    if block_width is not None:
        from rescue_des.hazards.collapse import passable

        blocked = ~passable(city.road_width, block_width, passage_width, lanes)
        partial = (block_width >= 1.0) & ~blocked
        if partial.any():
            ax.add_collection(LineCollection(segs[partial], colors="#ff9900", linewidths=1.0, zorder=4))
            handles.append(
                Line2D([], [], color="#ff9900", lw=1, label=f"passable, ≥ 1 m blocked ({int(partial.sum())})")
            )
        if blocked.any():
            ax.add_collection(LineCollection(segs[blocked], colors="#d62728", linewidths=2.6, zorder=5))
            handles.append(Line2D([], [], color="#d62728", lw=2.6, label=f"impassable road ({int(blocked.sum())})"))
    pop = city.population
    for nodes, marker, colour, name in (
        (pop.fire_brigades, "^", "#d62728", "fire brigade"),
        (pop.police_forces, "s", "#1f77b4", "police force"),
        (pop.ambulance_teams, "P", "#ffffff", "ambulance team"),
    ):
        if len(nodes):
            xy = city.node_xy[nodes]
            ax.scatter(xy[:, 0], xy[:, 1], marker=marker, c=colour, edgecolors="k", s=36, zorder=6)
            handles.append(Line2D([], [], marker=marker, ls="", mfc=colour, mec="k", label=f"{name} ({len(nodes)})"))
    if len(pop.fire_points):
        xy = city.building_xy[pop.fire_points]
        ax.scatter(xy[:, 0], xy[:, 1], marker="*", c="#ff4500", edgecolors="k", s=160, zorder=7)
        handles.append(
            Line2D([], [], marker="*", ls="", mfc="#ff4500", mec="k", ms=12, label=f"fire point ({len(xy)})")
        )

    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        title or f"{city.name}: {city.n_buildings} buildings, {city.n_roads} roads, {prepared.paths.n_paths} paths"
    )
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    save_figure(fig, out)
    plt.close(fig)
    return out
