"""``bench/agent_shares.py``'s probe: a kind made inert never acts, and the others still do."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.fixture()
def bench_module():
    sys.path.insert(0, str(BENCH))
    try:
        import agent_shares
        import bench_engine

        yield bench_engine, agent_shares
    finally:
        sys.path.remove(str(BENCH))


@pytest.mark.slow
def test_an_inert_kind_never_acts_and_the_rest_of_the_run_goes_on(bench_module) -> None:
    bench_engine, agent_shares = bench_module
    plain = bench_engine.measure("default", "all", 40, 1, "")
    no_police = bench_engine.measure("default", "all", 40, 1, "", inert=[agent_shares.KINDS["police"]])
    no_civilians = bench_engine.measure("default", "all", 40, 1, "", inert=[agent_shares.KINDS["civilians"]])
    assert plain["decisions"] > 0 and no_police["decisions"] == 0
    assert no_civilians["decisions"] > 0  # the police still choose
    assert no_civilians["messages"] < plain["messages"]  # but nobody shouts for help
    assert len({plain["digest"], no_police["digest"], no_civilians["digest"]}) == 3
    assert plain["humans"] == no_police["humans"] == no_civilians["humans"]  # inert, not removed


@pytest.mark.slow
def test_taped_routing_is_the_same_run_with_every_route_read_off_the_tape(bench_module) -> None:
    bench_engine, _ = bench_module
    plain = bench_engine.measure("default", "all", 40, 1, "")
    taped = bench_engine.measure("default", "all", 40, 2, "", free_routing=True)
    assert taped["digest"] == plain["digest"]  # the probe checks this too, for every timed run
    assert taped["taped_routes"] > 100 and taped["tape_left"] == 0  # each question answered, in order


def test_interleaved_rounds_keep_each_case_s_fastest_round_and_its_largest_peak(bench_module) -> None:
    bench_engine, _ = bench_module
    results: dict = {}
    for cpu, peak in ((2.0, 100.0), (1.5, 90.0), (1.8, 120.0)):
        kept = bench_engine.keep_best(results, ("default", "all"), {"cpu_s": cpu, "run_s": cpu + 0.1, "peak_mb": peak})
    assert kept == results[("default", "all")] == {"cpu_s": 1.5, "run_s": 1.6, "peak_mb": 120.0}
    bench_engine.keep_best(results, ("default", "none"), {"cpu_s": 0.2, "run_s": 0.2, "peak_mb": 50.0})
    assert results[("default", "none")]["cpu_s"] == 0.2 and results[("default", "all")]["cpu_s"] == 1.5


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "needle"),
    [(["--rounds", "0"], "at least 1"), (["--repeat", "0"], "at least 1"), (["--rounds", "x"], "invalid int value")],
)
def test_bench_engine_refuses_bad_arguments_in_one_line_with_exit_code_2(args, needle) -> None:
    out = subprocess.run(
        [sys.executable, str(BENCH / "bench_engine.py"), *args], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr
