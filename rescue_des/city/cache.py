"""The prepared city of a scenario, kept per process for the next run of the same city.

A landscape, a learning chain or ``reproduce`` runs one map hundreds of times, each run in a
worker that has run it before. Loading or generating the city, its paths and partitions, and the
tables a run derives from the map alone (``PreparedCity.memo``: sight, fire view factors, refuge
distances) cost about a tenth of a 300-cycle run on the papers' map and on the default city
(``bench/bench_kept_city.py``); a worker keeps the last two prepared cities and hands the
same one to the next run of that city. A kept city is read-only throughout
(``PreparedCity.make_read_only``): a run that tried to write to it would raise.

Two scenarios share a prepared city only when everything that makes it is equal: the scenario's
name (a generated city carries it), its ``[map]`` and ``[population]`` sections, its free police
(the partitions), and, for a map from files, the folder it resolves to with every file's size,
modification and change times and inode, so that a map edited between runs in one long-lived
process (a Dask worker) is read again. What a run derives from scenario values other than these is memoised
under keys that hold those values, and runs only read what the prepared city holds, so a run
with a kept city is the run with a fresh one (the same event digest: tested).
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Hashable
from pathlib import Path

from rescue_des.city.prepared import PreparedCity, prepare_city
from rescue_des.scenario import Scenario

KEPT_CITIES = 2  # a reproduce command alternates two scenarios of one map; a big city is hundreds of MB

_kept: OrderedDict[Hashable, PreparedCity] = OrderedDict()
_lock = threading.Lock()  # a Dask worker may run several runs at once, in threads
_building: dict[Hashable, threading.Lock] = {}  # one lock per city being made


def city_key(scenario: Scenario) -> Hashable:
    """Everything a prepared city is made of (see the module's docstring)."""
    files: tuple = ()
    folder = ""
    if scenario.map.format != "generated":
        from rescue_des.city.load import map_folder

        found = map_folder(scenario)
        folder = str(found.resolve())
        files = tuple(sorted(_signature(found)))
    return (
        scenario.name,
        scenario.map.model_dump_json(),
        scenario.population.model_dump_json(),
        scenario.police.free_police,
        folder,
        files,
    )


def _signature(folder: Path):
    for root, _dirs, names in os.walk(folder):
        for name in names:
            st = os.stat(os.path.join(root, name))
            yield (
                os.path.relpath(os.path.join(root, name), folder),
                st.st_size,
                st.st_mtime_ns,
                st.st_ctime_ns,
                st.st_ino,
            )


#: the memo key under which a prepared city made here keeps the ``city_key`` it was made for
MADE_FOR = ("city_key",)


def check_prepared_for(prepared: PreparedCity, scenario: Scenario) -> None:
    """A prepared city made here for another scenario's map or population is refused (a run
    would report one scenario and simulate another); one made elsewhere is taken as it is."""
    made_for = prepared.kept(MADE_FOR)
    if made_for is not None and made_for != city_key(scenario):
        raise ValueError(
            f"prepared was made for another map or population ({prepared.city.name!r}, "
            f"{prepared.city.n_buildings} buildings) than scenario {scenario.name!r}'s: "
            "pass prepared_city(scenario), or no prepared"
        )


def prepared_city(scenario: Scenario) -> PreparedCity:
    """The scenario's prepared city: the kept one when this process made it before, else a new
    one (loaded, prepared and kept, the least recently used beyond ``KEPT_CITIES`` let go)."""
    key = city_key(scenario)
    with _lock:
        building = _building.setdefault(key, threading.Lock())
    with building:  # threads that want the same city wait for the one that makes it
        with _lock:
            prepared = _kept.get(key)
            if prepared is not None:
                _kept.move_to_end(key)
                return prepared
        from rescue_des.city.load import load_city

        prepared = prepare_city(load_city(scenario), scenario.police.free_police, seed=scenario.map.generate.seed)
        prepared.memo(MADE_FOR, lambda: key)  # what it was made for: a run handed it checks it is its own
        prepared.make_read_only()
        with _lock:
            _kept[key] = prepared
            while len(_kept) > KEPT_CITIES:
                gone, _ = _kept.popitem(last=False)
                _building.pop(gone, None)
        return prepared


def forget_cities() -> None:
    """Let every kept city go (tests; a caller that wants the memory back)."""
    with _lock:
        _kept.clear()
        _building.clear()
