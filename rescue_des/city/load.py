"""Where a city comes from: a scenario's ``[map]`` section, or a map folder given directly.

A folder with ``map.gml`` is a GML map; one with ``node.bin`` a legacy map. For a generated
map the scenario's ``[population]`` places people and fires; maps with population files
(``gisini.txt``, ``scenario.xml``) bring their own.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from rescue_des.city.model import City
from rescue_des.errors import MapFormatError, RescueDesError, ScenarioError
from rescue_des.scenario import Scenario, default_scenario, load_scenario

#: population kinds a scenario's ``[population.keep]`` may thin, with the file that lists them
KEEP_KINDS = ("civilians", "fire_brigades", "police_forces", "ambulance_teams", "fire_points")


def detect_format(folder: Path) -> str:
    if (folder / "map.gml").exists():
        return "gml"
    if (folder / "node.bin").exists():
        return "legacy"
    raise MapFormatError("not a map folder: expected map.gml (GML) or node.bin (legacy)", path=folder)


def load_map_dir(folder: str | Path, fmt: str | None = None) -> City:
    folder = Path(folder)
    if not folder.is_dir():
        raise MapFormatError(
            "is a file, expected a map folder" if folder.exists() else "map folder not found", path=folder
        )
    fmt = fmt or detect_format(folder)
    if fmt == "legacy":
        from rescue_des.city.legacy import load_legacy

        return load_legacy(folder)
    from rescue_des.city.gml import load_gml

    return load_gml(folder)


def load_city(scenario: Scenario) -> City:
    if scenario.map.format == "generated":
        from rescue_des.city.generate import CityParams, generate_city

        pop = scenario.population
        params = CityParams(
            buildings=scenario.map.generate.buildings,
            refuges=pop.refuges,
            civilians=pop.civilians,
            fire_brigades=pop.fire_brigades,
            police_forces=pop.police_forces,
            ambulance_teams=pop.ambulance_teams,
            fire_points=pop.fire_points,
            population_seed=pop.seed,
        )
        city = generate_city(params, seed=scenario.map.generate.seed, name=scenario.name)
        _check_generated_population(scenario, city)
        return city
    city = load_map_dir(map_folder(scenario), scenario.map.format)
    if not scenario.map.use_map_blockades:
        city = replace(city, initial_block_width=None)
    city = keep_population(city, scenario)
    if scenario.population.seed is not None:  # the same numbers of each kind, placed anew
        from rescue_des.city.generate import place_population

        city = place_population(city, scenario.population.seed)
    return city


def _check_generated_population(scenario: Scenario, city: City) -> None:
    """A generated city too small for what the scenario asks says so (it used to hand out fewer)."""
    pop, got = scenario.population, city.population
    for key, asked, placed in (
        ("refuges", pop.refuges, len(city.refuges)),
        ("civilians", pop.civilians, len(got.civilians)),
        ("fire_points", pop.fire_points, len(got.fire_points)),
    ):
        if placed < asked:
            raise ScenarioError(
                f"key population.{key}: {asked} asked, but the generated city of {city.n_buildings} buildings "
                f"has room for {placed} (refuges and centres take buildings of their own; give more map.generate.buildings)",
                path=scenario.source or scenario.name,
            )


def map_folder(scenario: Scenario) -> Path:
    """The scenario's map folder on the search path (``city.mapsearch``), or one line naming the
    scenario, its key and every place looked in."""
    from rescue_des.city.mapsearch import MAPS_ENV, candidates, find_map_folder

    found = find_map_folder(scenario.base_dir, scenario.map.path)
    if found is not None:
        return found
    places = candidates(scenario.base_dir, scenario.map.path)
    if places[0].is_file():
        raise ScenarioError(f"key map.path: {places[0]} is a file, expected a map folder", path=scenario.source or None)
    looked = ", ".join(str(c) for c in places)
    raise ScenarioError(
        f"key map.path: map folder {scenario.map.path!r} not found (looked in {looked}); "
        f"give --map-dir FOLDER or set {MAPS_ENV}{fetch_hint(scenario.map.path)}",
        path=scenario.source or scenario.name,
    )


def fetch_hint(folder: str | Path) -> str:
    """The end of a missing map's line: the command that downloads it, when it is a map that can be fetched."""
    from rescue_des.city.fetch import FetchError, load_manifest, resolve

    if len(Path(folder).parts) != 1:  # a fetched map is a folder of its own on the search path
        return ""
    try:
        entry = resolve(str(folder), load_manifest())
    except FetchError:
        return ""
    return f", or `rescue-des maps fetch {entry.name}` downloads it"


def keep_population(city: City, scenario: Scenario) -> City:
    """The first N of each kind that ``[population.keep]`` names, in the map file's order."""
    keep = scenario.population.keep
    changes = {}
    for kind in KEEP_KINDS:
        n = getattr(keep, kind)
        have = getattr(city.population, kind)
        if n is None:
            continue
        if n > len(have):
            raise ScenarioError(
                f"key population.keep.{kind}: {n} requested but the map lists {len(have)}",
                path=scenario.source or scenario.name,
            )
        changes[kind] = have[:n]
    return replace(city, population=replace(city.population, **changes)) if changes else city


def scenario_at(target: str | Path | None) -> Scenario:
    """What the command line means by a scenario: a scenario file, a map folder (the default
    scenario on that map, named after the folder), a shipped scenario's name (``vc2006``, when no
    file or folder here has that name), or None (the embedded default). A file of a map folder, or
    any other file that is not ``.toml``, is refused naming what was expected."""
    if target is None:
        return default_scenario()
    from rescue_des.scenarios_index import by_name

    shipped = by_name(target)
    if shipped is not None:
        return load_scenario(shipped)
    target = Path(target)
    if target.is_dir():
        fmt = detect_format(target)
        return default_scenario().with_changes(
            **{"name": target.resolve().name, "map.format": fmt, "map.path": str(target.resolve())}
        )
    if target.exists() and target.suffix.lower() != ".toml":
        try:
            detect_format(target.parent)
        except RescueDesError:
            raise ScenarioError("expected a scenario .toml or a map folder", path=target) from None
        raise ScenarioError(f"is a file of the map folder {target.parent}; give the folder itself", path=target)
    return load_scenario(target)
