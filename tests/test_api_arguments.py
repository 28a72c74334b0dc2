"""The Python API checks its arguments as the CLI does: a clear error naming the argument, not a
crash inside simpy or numpy, nor a run of something else (``rescue_des.arguments``)."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_des import engine, load_scenario, run
from rescue_des.errors import CoefficientsError, OutputError
from rescue_des.scenario import parse_scenario


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(None)


@pytest.mark.parametrize(
    ("kwargs", "error", "needle"),
    [
        ({"cycles": 0}, ValueError, "cycles must be from 1 to 100000"),
        ({"cycles": -5}, ValueError, "cycles"),
        ({"cycles": 10**12}, ValueError, "cycles"),
        ({"cycles": 2.5}, TypeError, "cycles must be a whole number"),
        ({"cycles": "10"}, TypeError, "cycles"),
        ({"seed": 1.7}, TypeError, "seed must be a whole number"),
        ({"seed": "3"}, TypeError, "seed"),
        ({"seed": -1}, ValueError, "seed must be from 0"),
        ({"seed": 2**64}, ValueError, "seed"),
        ({"responders": "some"}, ValueError, "responders must be one of 'all', 'none'"),
        ({"police": 3}, ValueError, "police must be one of"),
        ({"police": "nonsense", "responders": "none"}, ValueError, "police"),
        ({"prepared": "x"}, TypeError, "prepared must be a PreparedCity"),
        ({"coefficients": "nofile.json"}, CoefficientsError, "not found"),
        ({"coefficients": {"alpha": [1, 2]}}, CoefficientsError, "key 'alpha'"),
        ({"coefficients": {"alpha": "abc"}}, CoefficientsError, "key 'alpha'"),
        ({"coefficients": 5}, TypeError, "coefficients must be"),
        (
            {"police": "prl", "coefficients": {"police": {"0": {"alpha": [float("nan")] * 8}}}},
            CoefficientsError,
            "police.0.alpha[0]",
        ),
        ({"police": "belbic", "coefficients": {"method": "prl", "alpha": [1] * 8}}, CoefficientsError, "'prl'"),
        ({"mcap": "x.txt"}, OutputError, "ending in .mcap"),
        ({"rerun": "x.mcap"}, OutputError, "ending in .rrd"),
    ],
)
def test_bad_arguments_name_themselves(scenario, tmp_path, monkeypatch, kwargs, error, needle):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(error) as info:
        run(scenario, **{"cycles": 3, **kwargs})
    assert needle in str(info.value)
    assert not list(tmp_path.iterdir())  # nothing was written


def test_good_arguments_of_other_types_are_taken(scenario, tmp_path):
    """numpy integers and a scenario's path are what a script often has at hand."""
    a = run(scenario, seed=np.int64(2), cycles=np.int64(3))
    b = run(scenario, seed=2, cycles=3)
    assert a.digest == b.digest and a.cycles == 3
    fixed = run(scenario, seed=2, cycles=3, police="fixed", coefficients={"alpha": [1, 0, 0, 0, 0, 0, 0, 0]})
    assert fixed.cycles == 3


def test_a_scenario_path_is_read(tmp_path):
    (tmp_path / "s.toml").write_text("[run]\ncycles = 3\n")
    assert run(tmp_path / "s.toml").cycles == 3
    with pytest.raises(TypeError, match="scenario must be a Scenario"):
        run(42)


def test_a_map_folder_is_read_as_on_the_command_line(tmp_path):
    """``run(folder)`` is the default scenario on that map, as ``rescue-des run FOLDER``."""
    from tests.test_gml import TINY_AREAS, TINY_NODES, make_gml, write_map

    folder = write_map(tmp_path / "tiny", make_gml(TINY_NODES, TINY_AREAS))
    result = run(folder, cycles=3)
    assert result.cycles == 3 and result.scenario == "tiny"


def test_a_simulation_runs_once(scenario):
    sim = engine.Simulation(scenario, seed=1, cycles=3)
    sim.run()
    with pytest.raises(RuntimeError, match="has run already"):
        sim.run()


@pytest.mark.parametrize("data", [None, [1, 2], "name = 'x'"])
def test_parse_scenario_takes_a_dict(data):
    with pytest.raises(TypeError, match="dict of scenario keys"):
        parse_scenario(data)


def test_a_prepared_city_of_another_map_is_refused(scenario):
    """It ran the default scenario on the GML test map and reported it as the default."""
    from rescue_des.city.cache import prepared_city

    other = prepared_city(scenario.with_changes(**{"population.civilians": 5}))
    with pytest.raises(ValueError, match="another map or population"):
        run(scenario, seed=1, cycles=3, prepared=other)
    assert run(scenario, seed=1, cycles=3, prepared=prepared_city(scenario)).cycles == 3
