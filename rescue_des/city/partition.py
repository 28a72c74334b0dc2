"""Police partitions: k-means over path midpoints, one partition per assigned police (docs/model.md, Paths and partitions).

The BELBIC paper gives each police a territory and keeps two or three "free" police who
roam the whole map; ``free_police`` of them get partition -1. Seeded, so the same scenario
and seed give the same partitions.
"""

from __future__ import annotations

import numpy as np
from scipy.cluster.vq import kmeans2

from rescue_des.city.paths import Paths


def path_midpoints(paths: Paths, road_mid: np.ndarray) -> np.ndarray:
    counts = np.diff(paths.offsets).astype(np.float64)
    x = np.bincount(paths.road_path, weights=road_mid[:, 0], minlength=paths.n_paths) / counts
    y = np.bincount(paths.road_path, weights=road_mid[:, 1], minlength=paths.n_paths) / counts
    return np.column_stack([x, y])


def assigned_count(n_police: int, free_police: int) -> int:
    """Police with a territory: all but the free ones, at least one when there is any police."""
    if n_police == 0:
        return 0
    return max(1, n_police - free_police)


def partition_paths(midpoints: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Partition label 0..k-1 of each path; every label is used at least once when k ≤ paths."""
    n = len(midpoints)
    if k <= 0 or n == 0:
        return np.full(n, -1, np.int64)
    if k >= n:
        return np.arange(n, dtype=np.int64) % k
    _, labels = kmeans2(midpoints, k, minit="++", seed=rng, iter=30)
    labels = labels.astype(np.int64)
    # k-means can leave a cluster empty; give each empty one the path farthest from its own centre
    for empty in np.setdiff1d(np.arange(k), labels):
        centres = np.array([midpoints[labels == j].mean(axis=0) for j in range(k) if np.any(labels == j)])
        used = [j for j in range(k) if np.any(labels == j)]
        d = np.linalg.norm(midpoints - centres[np.searchsorted(used, labels)], axis=1)
        sizes = np.bincount(labels, minlength=k)
        d[sizes[labels] <= 1] = -1
        labels[int(np.argmax(d))] = empty
    return labels
