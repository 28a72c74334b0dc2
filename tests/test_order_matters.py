"""The police's order matters on the papers' own map (a sentinel, not the statistics).

On the RoboCup 2006 Virtual City with the papers' full population (``scenarios/vc2006.toml``:
least-fiery brigades, RCRS's clear rate) the landscape over ten seeds (rescue_des 0.7.0) puts random order
3.0 points below α = 1 (p = 0.11; 13.4 and 7.1 below on its 7th and 10th seeds) and the police
standing still 22 below: civilians and ambulances wait behind the roads a random police leaves
for later, and a fire the police never open the way to escapes (667 buildings on its 3rd seed,
none under α = 1). Three seeds of that landscape check
both channels stay open; if the world stopped caring which road is cleared first, the first
test would fail, and if fires no longer needed the police, the second would.
"""

from __future__ import annotations

import numpy as np
import pytest

from rescue_des.landscape import Cell, landscape_seeds, reference_rows, run_cell
from tests.conftest import REPO, SAMPLE_MAPS

ORDER_SEEDS = (6, 9)  # the 7th and 10th seed of `rescue-des landscape scenarios/vc2006.toml`
FIRE_SEED = 2  # the 3rd: the fire escapes when the police stand still


class _Runs(dict):
    """One reference row's runs by seed index, each run the first time a test asks for it (so the
    fast tier, which keeps only the fire test, makes two runs of the six)."""

    def __init__(self, run) -> None:
        super().__init__()
        self._run = run

    def __missing__(self, i: int) -> dict:
        self[i] = self._run(i)
        return self[i]


@pytest.fixture(scope="module")
def outcomes() -> dict[str, dict[int, dict]]:
    if not (SAMPLE_MAPS / "vc-legacy" / "node.bin").exists():
        pytest.skip(f"{SAMPLE_MAPS / 'vc-legacy'} not found (no sample maps on the map search path)")
    from rescue_des.scenario import load_scenario

    scen = load_scenario(REPO / "scenarios" / "vc2006.toml")
    seeds = landscape_seeds(scen, 10)
    rows = {row.name: row for row in reference_rows()}
    return {
        name: _Runs(lambda i, row=rows[name]: run_cell(Cell(scen, row, seeds[i], None)))
        for name in ("uniform", "random order", "police standing still")
    }


def _mean(runs: dict[int, dict], key: str, indices: tuple[int, ...]) -> float:
    return float(np.mean([runs[i][key] for i in indices]))


@pytest.mark.slow  # four full runs on the 2006 Virtual City
def test_random_order_scores_below_uniform(outcomes):
    uniform, shuffled = outcomes["uniform"], outcomes["random order"]
    assert _mean(shuffled, "score", ORDER_SEEDS) < _mean(uniform, "score", ORDER_SEEDS) - 5
    assert all(uniform[i]["decisions"] > 0 and shuffled[i]["decisions"] > 0 for i in ORDER_SEEDS)


def test_police_standing_still_let_the_fire_escape(outcomes):
    uniform, still = outcomes["uniform"][FIRE_SEED], outcomes["police standing still"][FIRE_SEED]
    assert still["burnt_buildings"] > uniform["burnt_buildings"] + 100
    assert still["score"] < uniform["score"] - 20
    assert still["decisions"] == 0
