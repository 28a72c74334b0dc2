"""What the police's choices turned on: from a recording's decisions alone, how often each
feature told the candidates apart, and how often another weight on it would have changed the
choice.

A landscape of fixed α (``rescue-des landscape``) answers "does the order matter here?" with
hundreds of runs; this answers a narrower question from one run: would another α have *chosen*
differently at all? Each recorded decision holds its α and the features and values of its top
candidates (``agents.police.TOP_CANDIDATES``, the chosen one among them). For each feature i
and factor f (×5 and ×0.05: the landscape's default rows where the recorded α is α = 1), the
decision is scored again with the recorded αᵢ × f, and counts as changed when another recorded
candidate's value then exceeds the chosen one's by more than the features' 4-decimal rounding
could account for. A candidate left out of the recording could only add changes, so the shares
are lower bounds. Decisions whose chosen candidate was not the best of its values (ε-greedy
exploring, or a chooser of the caller's own), decisions with one candidate, and decisions that
cannot be scored again (a field missing or of the wrong shape, numbers too large to add) are
left out of the shares and counted apart.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from rescue_des.json_input import loads
from rescue_des.police.features import FEATURE_NAMES, N_FEATURES

FACTORS = (5.0, 0.05)
HALF_UNIT = 5e-5  # a recorded feature is within this of its value (``Decision.features``: 4 decimals)
LARGEST = 1e300  # a value beyond this, times the largest factor, could overflow: not scored
NEEDS = slice(3, None)  # the count features: locked or buried agents of each kind, civilians, requests


def _parsed(value: Any) -> Any:
    """A field as it was written: the loader keeps a column as JSON text when one of its values
    fits no Arrow type (an integer beyond 64 bits in one decision), and every row comes back so."""
    if isinstance(value, str):
        try:
            return loads(value)
        except ValueError:
            return None
    return value


def _decision_arrays(row: dict) -> tuple[np.ndarray, np.ndarray, int] | None:
    """(α, features of the recorded candidates, position of the chosen one), or None for a
    decision that cannot be scored again (missing or ragged fields, the chosen not recorded,
    numbers too large to add)."""
    alpha, cands, feats = (_parsed(row.get(k)) for k in ("alpha", "candidates", "features"))
    chosen = row.get("chosen_path")
    if not alpha or not cands or not feats or len(cands) != len(feats) or chosen not in cands:
        return None
    try:
        a = np.asarray(alpha, float)
        c = np.asarray(feats, float)
    except (TypeError, ValueError, OverflowError):  # not numbers, ragged, or an integer beyond any float
        return None
    if a.shape != (N_FEATURES,) or c.shape != (len(cands), N_FEATURES):
        return None
    if not (np.isfinite(a).all() and np.isfinite(c).all()):
        return None
    if float(np.abs(c).max()) * float(np.abs(a).sum()) * max(FACTORS) > LARGEST:
        return None
    return a, c, list(cands).index(chosen)


def _changes(a: np.ndarray, c: np.ndarray, k: int) -> bool:
    """Whether weights ``a`` prefer another candidate to ``k`` beyond what the features'
    rounding could account for (each value within ``HALF_UNIT · Σ|a|``: a difference within twice it)."""
    v = c @ a
    others = np.delete(v, k)
    return bool(len(others)) and float(others.max()) > float(v[k]) + 2 * HALF_UNIT * float(np.abs(a).sum())


def decision_sensitivity(rows: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """The figures of the module's docstring for recorded decisions (``/decision`` rows):
    ``decisions``, ``scored`` (greedy choices among two or more recorded candidates),
    ``single_candidate``, ``not_greedy``, ``unreadable``, ``median_candidates`` of the scored,
    ``recorded_candidates`` (how many readable decisions recorded 1, 2, ... candidates: the
    recording keeps the top ``TOP_CANDIDATES``, so the last count is of that many or more),
    ``needs_differ`` (share of the scored in which some count feature — locked or buried agents,
    civilians, requests — is not the same for every recorded candidate), and per feature:
    ``differs`` (share of the scored in which it is not the same for every recorded candidate),
    ``median_spread`` (its max − min over them) and ``changed`` (factor → share of the scored
    whose choice changes with αᵢ × factor; lower bounds)."""
    counts = {"decisions": 0, "scored": 0, "single_candidate": 0, "not_greedy": 0, "unreadable": 0}
    spreads: list[np.ndarray] = []
    sizes: list[int] = []
    changed = np.zeros((N_FEATURES, len(FACTORS)), int)
    recorded: dict[int, int] = {}
    for row in rows:
        counts["decisions"] += 1
        arrays = _decision_arrays(row)
        if arrays is None:
            counts["unreadable"] += 1
            continue
        a, c, k = arrays
        recorded[len(c)] = recorded.get(len(c), 0) + 1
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
    differs = np.array(spreads) > HALF_UNIT if spreads else np.zeros((0, N_FEATURES), bool)
    spread = np.array(spreads) if spreads else np.zeros((0, N_FEATURES))
    features = {
        name: {
            "differs": float(differs[:, i].mean()) if n else None,
            "median_spread": float(np.median(spread[:, i])) if n else None,
            "changed": {f"x{f:g}": (float(changed[i, j] / n) if n else None) for j, f in enumerate(FACTORS)},
        }
        for i, name in enumerate(FEATURE_NAMES)
    }
    return {
        **counts,
        "median_candidates": float(np.median(sizes)) if sizes else None,
        "recorded_candidates": {str(m): recorded[m] for m in sorted(recorded)},
        "needs_differ": float(differs[:, NEEDS].any(axis=1).mean()) if n else None,
        "features": features,
    }
