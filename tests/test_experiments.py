"""Learning chains and executors: carry-over, resume after an interruption, identical results anywhere."""

from __future__ import annotations

import pytest

from rescue_des import load_scenario
from rescue_des.experiments import ChainSpec, execute, run_chain, welch
from rescue_des.police.coefficients import load_coefficients
from rescue_des.seeding import chain_seed

CYCLES = 25
SHORT = 10  # the identity tests do not get stronger with length
CARRY_CYCLES = 80  # enough for PRL to open paths and be rewarded in run 1


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(None)


@pytest.mark.slow
def test_chain_carries_coefficients_over(scenario, tmp_path):
    from rescue_des.runner import run

    chain = run_chain(ChainSpec(scenario, "prl", 2, str(tmp_path), record="none", cycles=CARRY_CYCLES))
    assert [r["run"] for r in chain.rows] == [1, 2]
    assert [r["seed"] for r in chain.rows] == [chain_seed(scenario.run.seed, k) for k in (1, 2)]
    first = load_coefficients(tmp_path / "coefficients" / "run-001.json")
    assert any(p["alpha"] != [1.0] * 8 for p in first["police"].values())  # run 1 learned something
    # run 2 of the chain is the run that starts from run 1's store, and not a fresh start
    seed = chain.rows[1]["seed"]
    carried = run(scenario, seed=seed, cycles=CARRY_CYCLES, police="prl", coefficients=first)
    fresh = run(scenario, seed=seed, cycles=CARRY_CYCLES, police="prl")
    assert chain.rows[1]["digest"] == carried.digest != fresh.digest


def test_resume_continues_as_if_never_interrupted(scenario, tmp_path):
    # short runs suffice: BELBIC updates α from the first decisions, so every run starts elsewhere
    whole = run_chain(ChainSpec(scenario, "belbic", 3, str(tmp_path / "whole"), record="none", cycles=SHORT))
    assert len({tuple(r["alpha_mean"]) for r in whole.rows}) == 3
    run_chain(ChainSpec(scenario, "belbic", 1, str(tmp_path / "cut"), record="none", cycles=SHORT))
    seen = []
    resumed = run_chain(
        ChainSpec(scenario, "belbic", 3, str(tmp_path / "cut"), record="none", cycles=SHORT, resume=True),
        on_row=seen.append,
    )
    assert [r.get("resumed", False) for r in seen] == [True, False, False]
    assert [r["digest"] for r in resumed.rows] == [r["digest"] for r in whole.rows]
    assert [r["alpha_mean"] for r in resumed.rows] == [r["alpha_mean"] for r in whole.rows]


def test_resume_refuses_another_chain(scenario, tmp_path):
    run_chain(ChainSpec(scenario, "prl", 1, str(tmp_path), record="none", cycles=CYCLES))
    with pytest.raises(Exception, match="use another --out"):
        run_chain(ChainSpec(scenario, "belbic", 2, str(tmp_path), record="none", cycles=CYCLES, resume=True))


@pytest.mark.slow
def test_process_pool_and_dask_give_identical_results(scenario, tmp_path):
    def specs(root):
        return [
            ChainSpec(scenario, "uniform", 2, str(tmp_path / root / "u"), record="none", cycles=SHORT),
            ChainSpec(scenario, "prl", 2, str(tmp_path / root / "p"), gamma=0.2, record="none", cycles=SHORT),
        ]

    serial = execute(specs("serial"), jobs=1)
    pool = execute(specs("pool"), jobs=2)
    dask = execute(specs("dask"), jobs=2, scheduler="local")
    for a, b, c in zip(serial, pool, dask, strict=True):
        assert a.spec_name == b.spec_name == c.spec_name
        assert [r["digest"] for r in a.rows] == [r["digest"] for r in b.rows] == [r["digest"] for r in c.rows]
        assert a.scores == b.scores == c.scores


def test_welch_matches_hand_computation():
    a, b = [1.0, 2.0, 3.0, 4.0], [2.0, 4.0, 6.0, 8.0]
    # means 2.5 and 5, sample variances 5/3 and 20/3, n = 4: t = -2.5 / sqrt((5/3 + 20/3) / 4)
    t, p = welch(a, b)
    assert t == pytest.approx(-2.5 / ((5 / 3 + 20 / 3) / 4) ** 0.5)
    assert 0 < p < 1


def test_paired_difference_by_hand():
    from rescue_des.experiments import paired

    a, b = [3.0, 5.0, 4.0, 6.0], [1.0, 4.0, 4.0, 3.0]
    # differences 2, 1, 0, 3: mean 1.5, sd 1.29, t = 1.5 / (1.29 / 2) = 2.32 with 3 dof
    diff, p = paired(a, b)
    assert diff == 1.5
    assert p == pytest.approx(0.1027, abs=1e-3)  # 2 × P(T₃ > 2.324)


def test_a_pool_never_starts_more_workers_than_chains(scenario, tmp_path, monkeypatch):
    """--jobs 200 for two chains starts two processes (a fork-started pool starts all it is given)."""
    import concurrent.futures as cf

    asked = []

    class Counting(cf.ProcessPoolExecutor):
        def __init__(self, max_workers=None, **kwargs):
            asked.append(max_workers)
            super().__init__(max_workers=max_workers, **kwargs)

    monkeypatch.setattr(cf, "ProcessPoolExecutor", Counting)
    specs = [ChainSpec(scenario, m, 1, str(tmp_path / m), record="none", cycles=2) for m in ("uniform", "expert")]
    assert len(execute(specs, jobs=200)) == 2
    assert asked == [2]
