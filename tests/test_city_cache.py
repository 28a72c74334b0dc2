"""The prepared city kept per process: a run with the kept city is the run with a fresh one, and
only an equal city is shared (same scenario sections, same map files)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from rescue_des.city.cache import city_key, forget_cities, prepared_city
from rescue_des.city.legacy_writer import write_legacy
from rescue_des.city.load import load_city, scenario_at
from rescue_des.city.prepared import prepare_city
from rescue_des.runner import run
from rescue_des.scenario import default_scenario
from tests.conftest import make_tiny_city

CYCLES = 60


def fresh(scenario):
    return prepare_city(load_city(scenario), scenario.police.free_police, seed=scenario.map.generate.seed)


@pytest.fixture(autouse=True)
def no_kept_cities():
    forget_cities()
    yield
    forget_cities()


@pytest.mark.slow
def test_runs_on_a_kept_city_equal_runs_on_a_fresh_one():
    scen = default_scenario()
    kept = [run(scen, seed=s, cycles=CYCLES).digest for s in (1, 2, 1)]  # the second and third reuse
    assert prepared_city(scen) is prepared_city(scen)
    alone = [run(scen, seed=s, cycles=CYCLES, prepared=fresh(scen)).digest for s in (1, 2)]
    assert kept == [alone[0], alone[1], alone[0]]
    # a variant that keeps the city (no debris; another clear rate) shares it and runs as on its own
    for changes in ({"disaster.debris": False}, {"police.clear_rate": 5.0}, {"perception.range_m": 50.0}):
        variant = scen.with_changes(**changes)
        assert prepared_city(variant) is prepared_city(scen)
        assert (
            run(variant, seed=1, cycles=CYCLES).digest
            == run(variant, seed=1, cycles=CYCLES, prepared=fresh(variant)).digest
        )


def test_only_an_equal_city_is_shared():
    scen = default_scenario()
    same = scen.with_changes(**{"police.clear_rate": 7.0})
    assert city_key(same) == city_key(scen)
    for changes in (
        {"population.civilians": scen.population.civilians + 1},
        {"map.generate.buildings": scen.map.generate.buildings + 10},
        {"police.free_police": scen.police.free_police + 1},
        {"name": "another"},
    ):
        other = scen.with_changes(**changes)
        assert city_key(other) != city_key(scen), changes
        assert prepared_city(other) is not prepared_city(scen)


def test_a_map_edited_on_disk_is_read_again(tmp_path):
    folder = tmp_path / "m"
    write_legacy(make_tiny_city(), folder)
    scen = scenario_at(folder)
    first = prepared_city(scen)
    assert prepared_city(scen) is first
    node_bin = folder / "node.bin"
    st = node_bin.stat()
    os.utime(node_bin, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    assert prepared_city(scen) is not first


def test_a_kept_city_cannot_be_written():
    city = prepared_city(default_scenario()).city
    with pytest.raises(ValueError, match="read-only"):
        city.road_width[0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        city.population.civilians[0] = 0
    assert isinstance(city.node_xy, np.ndarray) and not city.node_xy.flags.writeable


def test_runs_take_their_city_from_the_cache(monkeypatch):
    """The engine asks the cache: a second run of the same city loads no map."""
    import rescue_des.city.load as load

    loads = []
    real = load.load_city
    monkeypatch.setattr(load, "load_city", lambda scenario: loads.append(1) or real(scenario))
    scen = default_scenario()
    run(scen, seed=1, cycles=5)
    run(scen.with_changes(**{"disaster.debris": False}), seed=2, cycles=5)
    assert len(loads) == 1


def test_everything_a_kept_city_holds_is_read_only():
    scen = default_scenario()
    run(scen, seed=1, cycles=5)  # builds the memo tables (sight, fire view factors, path geometry)
    prepared = prepared_city(scen)
    assert prepared._memo, "the run memoised no table"
    for array in (prepared.path_mid, prepared.path_partition, prepared.graph.head, prepared.city.building_ground_area):
        assert not array.flags.writeable
    weights = next(v for k, v in prepared._memo.items() if k[0] == "fire_weights")
    with pytest.raises(ValueError, match="read-only"):
        weights.data[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        prepared.refuge_distances()[1][0, 0] = 0.0
