"""V(P_k) = Σᵢ αᵢ c_ik and the choice of a path: greedy by default, ε-greedy optional."""

from __future__ import annotations

import numpy as np


def values(features: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    return features @ alpha


def choose(values_: np.ndarray, rng: np.random.Generator, policy: str = "greedy", epsilon: float = 0.0) -> int:
    """Index of the chosen candidate; ties go to the first (the lowest path index)."""
    if policy == "epsilon_greedy" and len(values_) > 1 and rng.random() < epsilon:
        return int(rng.integers(len(values_)))
    return int(np.argmax(values_))
