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
could account for, or ties it with a lower path index (the police's argmax takes the first of
equals, and candidates go in path order: a weight of 0 ties every candidate that differs only
in that feature). A candidate left out of the recording could only add changes, so the shares
are lower bounds. Decisions whose chosen candidate was not the best of its values (ε-greedy
exploring, or a chooser of the caller's own), decisions with one candidate, and decisions that
cannot be scored again (a field missing or of the wrong shape, numbers too large to add) are
left out of the shares and counted apart.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np

from rescue_des.json_input import loads
from rescue_des.police.features import FEATURE_NAMES, N_FEATURES

FACTORS = (5.0, 0.05)
HALF_UNIT = 5e-5  # a recorded feature is within this of its value (``Decision.features``: 4 decimals)
LARGEST = 1e300  # a value beyond this, times the largest factor, could overflow: not scored
NEEDS = slice(3, None)  # the count features: locked or buried agents of each kind, civilians, requests


#: the /decision columns this module reads
COLUMNS = ("alpha", "candidates", "features", "chosen_path")


def decision_rows(table) -> list[dict[str, Any]]:
    """A recording's decisions table (``Recording.decisions``) as the rows this module scores."""
    return table.select(list(COLUMNS)).to_pylist() if table.num_rows else []


def _parsed(value: Any) -> Any:
    """A field as it was written: the loader keeps a column as JSON text when one of its values
    fits no Arrow type (an integer beyond 64 bits in one decision), and every row comes back so."""
    if isinstance(value, str):
        try:
            return loads(value)
        except ValueError:
            return None
    return value


def _decision_arrays(row: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
    """(α, features of the recorded candidates, their paths, position of the chosen one), or
    None for a decision that cannot be scored again (missing or ragged fields, the chosen not
    recorded, numbers too large to add)."""
    alpha, cands, feats = (_parsed(row.get(k)) for k in ("alpha", "candidates", "features"))
    chosen = row.get("chosen_path")
    if not all(isinstance(x, list | tuple) and x for x in (alpha, cands, feats)):
        return None
    if len(cands) != len(feats) or chosen not in cands:
        return None
    try:
        a = np.asarray(alpha, float)
        c = np.asarray(feats, float)
        paths = np.asarray(cands, float)
    except (TypeError, ValueError, OverflowError):  # not numbers, ragged, or an integer beyond any float
        return None
    if a.shape != (N_FEATURES,) or c.shape != (len(cands), N_FEATURES) or paths.shape != (len(cands),):
        return None
    if not (np.isfinite(a).all() and np.isfinite(c).all()):
        return None
    if float(np.abs(c).max()) * float(np.abs(a).sum()) * max(FACTORS) > LARGEST:
        return None
    return a, c, paths, list(cands).index(chosen)


def _changes(weights: np.ndarray, c: np.ndarray, paths: np.ndarray, k: int, a: np.ndarray) -> np.ndarray:
    """For each row of ``weights`` (m × features), whether it would take another recorded
    candidate than ``k``, which the recorded weights ``a`` took: one of greater value beyond what
    the features' rounding could account for (each value within ``HALF_UNIT · Σ|row|``, a
    difference within twice it), or one of a lower path index tied with it — the same to the
    recorded decimals on every feature the row weighs, as a feature of weight 0 makes many —
    which the police's argmax takes first (candidates go in path order). A tie that ``a`` had
    too is not counted: ``a`` took ``k`` over it, so their features differ beyond the recorded
    decimals. The values are one matrix-vector product per row, the same float operations as
    scoring that row alone (a matrix product rounds otherwise, and a lead equal to the margin
    would then flip); the comparisons are batched."""
    v = np.stack([c @ w for w in weights])
    beyond = v > (v[:, k] + 2 * HALF_UNIT * np.abs(weights).sum(axis=1))[:, None]
    differ = c != c[k]
    same_for_weights = ~(differ[None, :, :] & (weights != 0)[:, None, :]).any(axis=2)
    same_for_a = ~differ[:, a != 0].any(axis=1)
    tie_won = same_for_weights & (~same_for_a & (paths < paths[k]))[None, :]
    hit = beyond | tie_won
    hit[:, k] = False
    return hit.any(axis=1)


def _scaled(a: np.ndarray) -> np.ndarray:
    """The weights ``a`` with one αᵢ times one factor, row (i, j) at ``i · len(FACTORS) + j``."""
    weights = np.repeat(a[None], N_FEATURES * len(FACTORS), axis=0)
    rows = np.arange(N_FEATURES * len(FACTORS))
    weights[rows, rows // len(FACTORS)] *= np.tile(FACTORS, N_FEATURES)
    return weights


def _counts() -> dict[str, int]:
    return {"decisions": 0, "scored": 0, "single_candidate": 0, "not_greedy": 0, "unreadable": 0}


def _scored(
    rows: Iterable[dict[str, Any]], counts: dict[str, int], recorded: dict[int, int] | None = None
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, int]]:
    """(α, features, paths, chosen position) of each decision that can be scored again, counting the
    rest into ``counts`` and, in ``recorded``, how many candidates each readable one recorded."""
    for row in rows:
        counts["decisions"] += 1
        arrays = _decision_arrays(row)
        if arrays is None:
            counts["unreadable"] += 1
            continue
        a, c, paths, k = arrays
        if recorded is not None:
            recorded[len(c)] = recorded.get(len(c), 0) + 1
        if len(c) < 2:
            counts["single_candidate"] += 1
            continue
        if _changes(a[None], c, paths, k, a)[0]:  # not the best of its own values: it explored
            counts["not_greedy"] += 1
            continue
        counts["scored"] += 1
        yield a, c, paths, k


class ScoredDecisions:
    """Recorded decisions read and checked once, for scoring many α on them (a landscape's rows,
    ``bench/choices.py``): ``counts`` as ``decision_sensitivity`` gives them, ``arrays`` the
    (α, features, paths, chosen position) of each scored one."""

    def __init__(self, rows: Iterable[dict[str, Any]]) -> None:
        self.counts = _counts()
        self.arrays = list(_scored(rows, self.counts))


def changed_by(rows: Iterable[dict[str, Any]] | ScoredDecisions, alpha: Sequence[float]) -> dict[str, Any]:
    """How often another whole α (a learner's, a search's) would have chosen another recorded
    candidate than the recorded decisions did: ``changed`` (share of the scored, a lower bound as
    above) beside the counts of ``decision_sensitivity``."""
    b = np.asarray(alpha, float)
    if b.shape != (N_FEATURES,) or not np.isfinite(b).all():
        raise ValueError(f"alpha: expected {N_FEATURES} finite numbers, got {list(alpha)!r}")
    decisions = rows if isinstance(rows, ScoredDecisions) else ScoredDecisions(rows)
    scored = decisions.counts["scored"]
    return {**decisions.counts, "changed": changed_count(decisions, b) / scored if scored else None}


def changed_count(decisions: ScoredDecisions, alpha: np.ndarray) -> int:
    """How many of the scored decisions ``alpha`` would have changed (``changed_by``'s share, as a
    count: several police's counts add up)."""
    return sum(bool(_changes(alpha[None], c, paths, k, a)[0]) for a, c, paths, k in decisions.arrays)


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
    counts = _counts()
    spreads: list[np.ndarray] = []
    sizes: list[int] = []
    changed = np.zeros((N_FEATURES, len(FACTORS)), int)
    recorded: dict[int, int] = {}
    for a, c, paths, k in _scored(rows, counts, recorded):
        sizes.append(len(c))
        spreads.append(c.max(axis=0) - c.min(axis=0))
        changed += _changes(_scaled(a), c, paths, k, a).reshape(N_FEATURES, len(FACTORS))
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
