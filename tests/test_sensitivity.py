"""analysis.sensitivity: what the police's choices turned on, from hand-built decisions and a run."""

from __future__ import annotations

import pytest

from rescue_des import analysis, run
from rescue_des.analysis.sensitivity import decision_sensitivity
from rescue_des.police.features import FEATURE_NAMES

ONES = [1.0] * 8


def feats(self_distance: float = 0.0, requests: float = 0.0, fire: float = 0.0) -> list[float]:
    return [self_distance, 0.0, fire, 0.0, 0.0, 0.0, 0.0, requests]


def decision(candidates, features, chosen, alpha=ONES) -> dict:
    return {"alpha": alpha, "candidates": candidates, "features": features, "chosen_path": chosen}


def test_a_choice_changes_only_where_another_weight_would_prefer_another():
    """Path 4 (near, no request) against path 7 (farther, two requests: 7.5): α = 1 takes 7
    (7 + 7.5 > 9); self ×5 takes 4 (45 > 42.5); requests ×0.05 takes 4 (9 > 7.375); self ×0.05
    and requests ×5 keep 7. A feature equal on both (fire 3) changes nothing either way."""
    rows = [decision([7, 4], [feats(7, 7.5, 3), feats(9, 0, 3)], chosen=7)]
    out = decision_sensitivity(rows)
    assert out["scored"] == 1 and out["median_candidates"] == 2
    f = out["features"]
    assert f["self_distance"]["changed"] == {"x5": 1.0, "x0.05": 0.0}
    assert f["requests"]["changed"] == {"x5": 0.0, "x0.05": 1.0}
    assert f["fire_distance"] == {"differs": 0.0, "median_spread": 0.0, "changed": {"x5": 0.0, "x0.05": 0.0}}
    assert f["self_distance"]["differs"] == 1.0 and f["self_distance"]["median_spread"] == pytest.approx(2.0)
    assert set(f) == set(FEATURE_NAMES)


def test_shares_are_over_the_scored_decisions_and_the_rest_is_counted_apart():
    changing = decision([7, 4], [feats(7, 7.5), feats(9, 0)], chosen=7)
    firm = decision([2, 3], [feats(9, 7.5), feats(1, 0)], chosen=2)  # best under every scaling tried
    explored = decision([2, 3], [feats(9, 7.5), feats(1, 0)], chosen=3)  # not the best of its values
    single = decision([5], [feats(3)], chosen=5)
    broken = [
        {"alpha": ONES, "candidates": [1, 2], "features": [feats(1)], "chosen_path": 1},  # ragged
        decision([1, 2], [feats(1), [1, 2]], chosen=1),  # a short feature row
        decision([1, 2], [feats(1), feats(2)], chosen=9),  # the chosen path not among the recorded
        decision([1, 2], [feats(10**400), feats(2)], chosen=1),  # beyond any float
        decision([1, 2], [feats(1), feats(2)], chosen=1, alpha=["a"] * 8),
        {"candidates": [1, 2], "features": [feats(1), feats(2)], "chosen_path": 1},  # no α
    ]
    out = decision_sensitivity([changing, firm, explored, single, *broken])
    assert (out["decisions"], out["scored"], out["not_greedy"], out["single_candidate"], out["unreadable"]) == (
        4 + len(broken),
        2,
        1,
        1,
        len(broken),
    )
    assert out["features"]["self_distance"]["changed"]["x5"] == 0.5


def test_ties_within_the_recorded_rounding_are_no_change():
    """Two candidates whose values differ by less than the features' 4-decimal rounding: the
    recorded choice (the first of equals) stands under every scaling."""
    rows = [decision([1, 2], [feats(5.00002), feats(5.0)], chosen=1)]
    out = decision_sensitivity(rows)
    assert out["scored"] == 1
    assert all(v == 0.0 for f in out["features"].values() for v in f["changed"].values())


def test_no_decisions_give_empty_figures():
    out = decision_sensitivity([])
    assert out["scored"] == 0 and out["median_candidates"] is None
    assert out["features"]["requests"] == {
        "differs": None,
        "median_spread": None,
        "changed": {"x5": None, "x0.05": None},
    }


def test_a_recorded_run_is_scored_and_printed(tmp_path, capsys):
    mcap = tmp_path / "r.mcap"
    result = run(None, seed=1, cycles=60, mcap=mcap)
    summary = analysis.summarize(mcap)
    sens = summary["decision_sensitivity"]
    assert sens["decisions"] == result.decisions > 0
    assert sens["scored"] + sens["single_candidate"] + sens["not_greedy"] + sens["unreadable"] == sens["decisions"]
    assert sens["not_greedy"] == 0 and sens["unreadable"] == 0  # uniform police are greedy; every field is there
    assert sens["scored"] > 0 and all(0 <= f["differs"] <= 1 for f in sens["features"].values())
    from rescue_des.analysis.report import main

    assert main(mcap) == 0
    assert "What the choices turned on" in capsys.readouterr().out
