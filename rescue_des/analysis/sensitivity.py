"""What the police's choices turned on: from a recording's decisions alone, how often each
feature told the candidates apart, and how often another weight on it would have changed the
choice.

A landscape of fixed α (``rescue-des landscape``) answers "does the order matter here?" with
hundreds of runs; this answers a narrower question from one run: would another α have *chosen*
differently at all? Each recorded decision holds its α and the features and values of its top
candidates (``agents.police.TOP_CANDIDATES``, the chosen one among them). For each feature i
and factor f (×5 and ×0.05, the landscape's default rows), the decision is scored again with
αᵢ·f and counts as changed when another recorded candidate's value then exceeds the chosen
one's by more than the features' rounding (4 decimals) could account for. A candidate left out
of the recording could only add changes, so the shares are lower bounds. Decisions whose chosen
candidate was not the best of its values (ε-greedy exploring, or a chooser of the caller's own)
and decisions with one candidate are left out of the shares and counted apart.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from rescue_des.police.features import FEATURE_NAMES, N_FEATURES

FACTORS = (5.0, 0.05)
ROUNDING = 5e-5  # half the last recorded decimal of a feature (``Decision.features``: 4 decimals)


def _decision_arrays(row: dict) -> tuple[np.ndarray, np.ndarray, int] | None:
    """(α, features of the recorded candidates, position of the chosen one), or None for a
    decision that cannot be scored again (missing or ragged fields, the chosen not recorded)."""
    alpha, cands, feats = row.get("alpha"), row.get("candidates"), row.get("features")
    chosen = row.get("chosen_path")
    if not alpha or not cands or not feats or len(cands) != len(feats) or chosen not in cands:
        return None
    try:
        a = np.asarray(alpha, float)
        c = np.asarray(feats, float)
    except (TypeError, ValueError, OverflowError):  # not numbers, ragged, or an integer beyond any float
        return None
    if (
        a.shape != (N_FEATURES,)
        or c.shape != (len(cands), N_FEATURES)
        or not (np.isfinite(a).all() and np.isfinite(c).all())
    ):
        return None
    return a, c, list(cands).index(chosen)


def _changes(a: np.ndarray, c: np.ndarray, k: int) -> bool:
    """Whether weights ``a`` prefer another candidate to ``k`` beyond the features' rounding."""
    v = c @ a
    others = np.delete(v, k)
    return bool(len(others)) and float(others.max()) > float(v[k]) + ROUNDING * float(np.abs(a).sum())


def decision_sensitivity(rows: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """The figures of the module's docstring for recorded decisions (``/decision`` rows):
    ``decisions``, ``scored`` (greedy choices among two or more recorded candidates),
    ``single_candidate``, ``not_greedy``, ``unreadable``, ``median_candidates`` of the scored,
    and per feature: ``differs`` (share of the scored in which it is not the same for every
    recorded candidate), ``median_spread`` (its max − min over them) and ``changed`` (factor →
    share of the scored whose choice changes with αᵢ × factor; lower bounds)."""
    counts = {"decisions": 0, "scored": 0, "single_candidate": 0, "not_greedy": 0, "unreadable": 0}
    spreads: list[np.ndarray] = []
    sizes: list[int] = []
    changed = np.zeros((N_FEATURES, len(FACTORS)), int)
    for row in rows:
        counts["decisions"] += 1
        arrays = _decision_arrays(row)
        if arrays is None:
            counts["unreadable"] += 1
            continue
        a, c, k = arrays
        if len(c) < 2:
            counts["single_candidate"] += 1
            continue
        if _changes(a, c, k):  # not the best of its own values: it explored
            counts["not_greedy"] += 1
            continue
        counts["scored"] += 1
        sizes.append(len(c))
        spreads.append(c.max(axis=0) - c.min(axis=0))
        for i in range(N_FEATURES):
            for j, f in enumerate(FACTORS):
                b = a.copy()
                b[i] *= f
                changed[i, j] += _changes(b, c, k)
    n = counts["scored"]
    s = np.array(spreads) if spreads else np.zeros((0, N_FEATURES))
    features = {
        name: {
            "differs": float(np.mean(s[:, i] > ROUNDING * 2)) if n else None,
            "median_spread": float(np.median(s[:, i])) if n else None,
            "changed": {f"x{f:g}": (float(changed[i, j] / n) if n else None) for j, f in enumerate(FACTORS)},
        }
        for i, name in enumerate(FEATURE_NAMES)
    }
    return {**counts, "median_candidates": float(np.median(sizes)) if sizes else None, "features": features}
