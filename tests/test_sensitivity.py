"""analysis.sensitivity: what the police's choices turned on, from hand-built decisions and a run."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_des import analysis, run
from rescue_des.analysis.sensitivity import HALF_UNIT, _changes, _scaled, changed_by, decision_sensitivity
from rescue_des.police.features import FEATURE_NAMES, N_FEATURES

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
    assert out["scored"] == 1 and out["median_candidates"] == 2 and out["needs_differ"] == 1.0
    assert out["recorded_candidates"] == {"2": 1}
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
        decision([1, 2], [feats(1e300), feats(2)], chosen=1),  # finite, but its values would overflow
        {"candidates": [1, 2], "features": [feats(1), feats(2)], "chosen_path": 1},  # no α
        {"alpha": ONES, "candidates": 5, "features": 7, "chosen_path": 1},  # numbers for lists
        {"alpha": {"a": 1}, "candidates": "12", "features": [feats(1)], "chosen_path": "1"},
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
    assert out["recorded_candidates"] == {"1": 1, "2": 3}  # the readable ones: single, and three of two


def test_values_apart_by_less_than_the_recorded_rounding_are_a_tie():
    """The chosen candidate's recorded value is one recorded unit (1e-4) below the other's: less
    than the 4-decimal rounding of eight features could account for, so it was (up to rounding)
    the best of its values, and no scaling tried makes the other beyond doubt better either."""
    rows = [decision([1, 2], [feats(5.0), feats(5.0001)], chosen=1)]
    out = decision_sensitivity(rows)
    assert out["scored"] == 1 and out["not_greedy"] == 0
    assert out["features"]["self_distance"]["differs"] == 1.0  # one recorded unit apart is "differs"
    assert all(v == 0.0 for f in out["features"].values() for v in f["changed"].values())
    beyond = decision_sensitivity([decision([1, 2], [feats(5.0), feats(5.01)], chosen=1)])
    assert beyond["not_greedy"] == 1  # 0.01 is beyond rounding: the choice was not the best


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


@pytest.mark.slow
def test_one_odd_decision_in_a_file_leaves_the_others_scored(tmp_path):
    """A decision whose feature is an integer beyond any float (valid JSON, valid for the schema)
    makes the loader keep the whole column as JSON text: that decision cannot be scored, every
    other one still is."""
    from rescue_des.record.mcap_read import read_mcap_content
    from tests.test_analysis import write_mcap

    mcap = tmp_path / "r.mcap"
    run(None, seed=1, cycles=60, mcap=mcap)
    before = analysis.summarize(mcap)["decision_sensitivity"]
    content = read_mcap_content(mcap)
    decisions = content.messages["/decision"]
    first_scored = next(i for i, d in enumerate(decisions) if len(d["candidates"]) >= 2)
    decisions[first_scored]["features"][0][0] = 10**400
    odd = write_mcap(tmp_path / "odd.mcap", {"/decision": decisions}, content.metadata["rescue_des"])
    after = analysis.summarize(odd)["decision_sensitivity"]
    assert after["unreadable"] == 1 and after["scored"] == before["scored"] - 1 > 0


def test_a_whole_alpha_changes_the_choices_it_would_make_otherwise():
    changing = decision([7, 4], [feats(7, 7.5), feats(9, 0)], chosen=7)  # self ×5 takes 4
    firm = decision([2, 3], [feats(9, 7.5), feats(1, 0)], chosen=2)
    self_heavy = [5.0, 1, 1, 1, 1, 1, 1, 1]
    assert changed_by([changing, firm], self_heavy) == {
        "decisions": 2,
        "scored": 2,
        "single_candidate": 0,
        "not_greedy": 0,
        "unreadable": 0,
        "changed": 0.5,
    }
    assert changed_by([changing, firm], ONES)["changed"] == 0.0  # the recorded α itself changes nothing
    assert changed_by([], ONES)["changed"] is None
    with pytest.raises(ValueError, match="alpha: expected 8 finite numbers"):
        changed_by([changing], [1.0] * 7)


def test_a_weight_of_zero_ties_candidates_and_the_lower_path_takes_it():
    """α = 1 took path 8 for its request; with the request weighed 0 ("self only") paths 3 and 8
    tie, and the police's argmax takes the first candidate, the lower path: a change. A tied
    candidate of a higher path (9) takes nothing; "req only" keeps 8."""
    self_only = [1.0, 0, 0, 0, 0, 0, 0, 0]
    req_only = [0.0, 0, 0, 0, 0, 0, 0, 1]
    lower = decision([3, 8], [feats(5, 0), feats(5, 5)], chosen=8)
    higher = decision([9, 8], [feats(5, 0), feats(5, 5)], chosen=8)
    assert changed_by([lower], self_only)["changed"] == 1.0
    assert changed_by([higher], self_only)["changed"] == 0.0
    assert changed_by([lower], req_only)["changed"] == 0.0
    # a tie α = 1 had too (the same features to the recorded decimals) is not counted: α = 1 took
    # 8 over 3, so their features differ beyond the decimals
    same = decision([3, 8], [feats(5, 5), feats(5, 5)], chosen=8)
    assert changed_by([same], self_only)["changed"] == 0.0 and changed_by([same], ONES)["not_greedy"] == 0


def test_the_variants_scored_together_round_as_each_scored_alone() -> None:
    """A lead of exactly the rounding margin decides on the last bit of the values: the 16
    variants of a decision, scored in one pass, must round as each row scored alone does (a
    matrix product of them all rounds otherwise and flips such choices)."""
    rng = np.random.default_rng(3)
    a = np.ones(N_FEATURES)
    weights = _scaled(a)
    paths = np.array([0.0, 1.0, 2.0])
    for _ in range(100):
        c0 = np.round(rng.random(N_FEATURES) * 10, 4)
        for r, w in enumerate(weights):
            c1 = c0.copy()
            c1[int(rng.choice(np.flatnonzero(w == 1.0)))] += 2 * HALF_UNIT * float(np.abs(w).sum())
            c = np.array([c0, c1, np.round(rng.random(N_FEATURES) * 10, 4)])
            assert _changes(weights, c, paths, 0, a)[r] == _changes(w[None], c, paths, 0, a)[0]
