"""Shared fixtures: the sample maps (skipped with a reason where absent) and a tiny hand-made city."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rescue_des.city.model import City, Population

REPO = Path(__file__).resolve().parents[1]
SHARED_MAPS = REPO.parent / "shared" / "maps"


@pytest.fixture
def kobe_dir() -> Path:
    path = SHARED_MAPS / "kobe-legacy"
    if not (path / "node.bin").exists():
        pytest.skip(f"{path} not found (the shared sample maps are not beside this checkout)")
    return path


@pytest.fixture
def gml_dir() -> Path:
    path = SHARED_MAPS / "test-gml"
    if not (path / "map.gml").exists():
        pytest.skip(f"{path} not found (the shared sample maps are not beside this checkout)")
    return path


def square(cx: float, cy: float, half: float) -> np.ndarray:
    return np.array([[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half], [cx - half, cy + half]])


def make_tiny_city(with_blocks: bool = True) -> City:
    """A 3×3 grid of nodes 100 m apart (12 roads) with a bent dead end and four buildings."""
    xs, ys = np.meshgrid([0.0, 100.0, 200.0], [0.0, 100.0, 200.0])
    nodes = np.column_stack([xs.ravel(), ys.ravel()])
    nodes = np.vstack([nodes, [[300.0, 0.0], [350.0, 50.0]]])  # 9, 10: a dead-end lane with a bend
    head, tail = [], []
    for row in range(3):
        for col in range(3):
            k = 3 * row + col
            if col < 2:
                head.append(k), tail.append(k + 1)
            if row < 2:
                head.append(k), tail.append(k + 3)
    head += [2, 9]
    tail += [9, 10]
    head_a, tail_a = np.array(head), np.array(tail)
    length = np.linalg.norm(nodes[head_a] - nodes[tail_a], axis=1)
    width = np.full(len(head), 6.0)
    width[-2:] = 3.0
    bxy = np.array([[50.0, 50.0], [150.0, 50.0], [50.0, 150.0], [150.0, 150.0]])
    blocks = np.zeros(len(head))
    if with_blocks:
        blocks[0] = 6.0
        blocks[3] = 2.5
    return City(
        name="tiny",
        node_xy=nodes,
        road_head=head_a,
        road_tail=tail_a,
        road_length=length,
        road_width=width,
        building_xy=bxy,
        building_footprint=tuple(square(x, y, 20.0) for x, y in bxy),
        building_floors=np.array([1, 2, 3, 1]),
        building_material=np.array([0, 1, 2, 0]),
        building_entrance=np.array([0, 1, 3, 4]),
        refuges=np.array([3]),
        fire_stations=np.array([2]),
        population=Population(
            civilians=np.array([0, 0, 1]),
            fire_brigades=np.array([4]),
            police_forces=np.array([0, 8]),
            ambulance_teams=np.array([6]),
            fire_points=np.array([1]),
        ),
        initial_block_width=blocks if with_blocks else None,
    )


@pytest.fixture
def tiny_city() -> City:
    return make_tiny_city()
