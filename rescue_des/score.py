"""Scores as pure functions of arrays (docs/model.md, Score).

* :func:`legacy_score`, the papers' ``V = (P + S/S₀) × √(B/B₀)``, over whatever humans the
  caller passes: pass every human (civilians and agents, "alive humanoids") for the papers'
  score, or only the civilians' arrays for the RCRS ``civilians_only`` variant.
* :func:`rsl21_score`, the current RCRS default ``N_alive × exp(−5 (1 − ΣHP / (10000 N)))``,
  with ``N`` the civilians counted, i.e. every civilian passed in, alive or dead (dead ones
  contribute HP 0, so deaths lower both factors). ``per="alive"`` normalises by the living
  instead (the mean health of the survivors).

Edge cases (chosen): with ``S₀ = 0`` the HP ratio is 0; with ``B₀ = 0`` the building ratio is
1; with no civilians the RSL21 score is 0.
"""

from __future__ import annotations

import math

import numpy as np

#: weight of a building's total area in B, indexed by fieryness 0–8 (*RCRS* score config)
FIERYNESS_WEIGHT = np.array([1.0, 0.66, 0.33, 0.0, 0.90, 0.75, 0.50, 0.25, 0.0])
HP_MAX = 10000.0


def building_area_saved(fieryness: np.ndarray, total_area: np.ndarray) -> float:
    """B = Σ total area × FIERYNESS_WEIGHT[fieryness].

    Summed by numpy's own (pairwise) sum, not a BLAS dot: OpenBLAS splits a long dot over its
    threads, so its last bits, and a run's digest, depended on the machine's core count, and
    its idle threads spun a second core for nothing."""
    f = np.asarray(fieryness, dtype=np.int64)
    if np.any((f < 0) | (f > 8)):
        raise ValueError("fieryness must be in 0..8")
    return float((np.asarray(total_area, dtype=float) * FIERYNESS_WEIGHT[f]).sum())


def legacy_score(
    alive_mask: np.ndarray,
    hp: np.ndarray,
    hp0_total: float,
    fieryness: np.ndarray,
    total_area: np.ndarray,
    total_area0: float | np.ndarray,
) -> dict[str, float]:
    """``(P + S/S₀) × √(B/B₀)`` with its parts.

    ``alive_mask``, ``hp``: the humans counted; ``hp0_total``: S₀, their summed HP at start;
    ``fieryness``, ``total_area``: per building now; ``total_area0``: B₀ (a number, or the
    per-building array, which is summed). Returns ``score``, ``humans_alive`` (P),
    ``hp_ratio`` (S/S₀) and ``building_ratio`` (B/B₀).
    """
    alive = np.asarray(alive_mask, dtype=bool)
    hp_arr = np.asarray(hp, dtype=float)
    p = int(alive.sum())
    s = float(np.maximum(hp_arr[alive], 0.0).sum())
    hp_ratio = s / float(hp0_total) if hp0_total > 0 else 0.0
    b0 = float(np.sum(total_area0))
    b = building_area_saved(fieryness, total_area)
    building_ratio = min(max(b / b0, 0.0), 1.0) if b0 > 0 else 1.0
    score = (p + hp_ratio) * math.sqrt(building_ratio)
    return {
        "score": score,
        "humans_alive": float(p),
        "hp_ratio": hp_ratio,
        "building_ratio": building_ratio,
    }


def rsl21_score(civilian_alive: np.ndarray, civilian_hp: np.ndarray, per: str = "counted") -> float:
    """``N_alive × exp(−5 (1 − ΣHP / (10000 N)))`` over the civilians passed in.

    ``per="counted"`` (default): N = every civilian passed; ``per="alive"``: N = N_alive.
    """
    alive = np.asarray(civilian_alive, dtype=bool)
    hp = np.asarray(civilian_hp, dtype=float)
    n_alive = int(alive.sum())
    if per == "counted":
        n = len(alive)
    elif per == "alive":
        n = n_alive
    else:
        raise ValueError(f"per must be 'counted' or 'alive', got {per!r}")
    if n == 0 or n_alive == 0:
        return 0.0
    health = float(np.clip(hp[alive], 0.0, HP_MAX).sum()) / (HP_MAX * n)
    return n_alive * math.exp(-5.0 * (1.0 - health))
