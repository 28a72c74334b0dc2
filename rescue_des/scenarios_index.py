"""The scenarios shipped with the package, found by name from any folder and listed with their maps.

In a checkout they are the top-level ``scenarios/`` folder; a built package carries the same files
as ``rescue_des/scenarios`` (pyproject's ``package-dir``), so a non-editable install finds them
too. A shipped scenario keeps its own folder as ``base_dir``: its ``[map] path`` is then looked for
on the map search path (``city.mapsearch``), as for any scenario file.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from rescue_des.errors import ScenarioError


def shipped_dir() -> Path:
    """The folder of the shipped scenarios: the installed package's, else the checkout's."""
    installed = resources.files("rescue_des").joinpath("scenarios")
    if installed.is_dir():
        return Path(str(installed))
    checkout = Path(__file__).resolve().parents[1] / "scenarios"
    if checkout.is_dir():
        return checkout
    raise ScenarioError(
        f"the shipped scenarios are missing: expected {installed} (an installed package) or {checkout} (a checkout); "
        "reinstall rescue_des"
    )


def shipped_names() -> list[str]:
    return sorted(p.stem for p in shipped_dir().glob("*.toml"))


def shipped_path(name: str) -> Path:
    """The file of the shipped scenario ``name`` (``vc2006`` or ``vc2006.toml``), or one line listing them."""
    stem = name[: -len(".toml")] if name.endswith(".toml") else name
    path = shipped_dir() / f"{stem}.toml"
    if not path.is_file():
        raise ScenarioError(
            f"no shipped scenario {stem!r}: expected one of {', '.join(shipped_names())} (`rescue-des scenario list`)"
        )
    return path


def by_name(target: str | Path) -> Path | None:
    """A command line's scenario given as a bare name (no folder, no suffix) that is not a file or
    folder here: the shipped scenario's file, or one line naming both places looked. Anything else
    is a path: None, and the caller reads it as before."""
    target = Path(target)
    if target.exists() or len(target.parts) != 1 or target.suffix:
        return None
    if (shipped_dir() / f"{target}.toml").is_file():
        return shipped_dir() / f"{target}.toml"
    raise ScenarioError(
        f"{target}: not a file or folder here, nor a shipped scenario (expected one of "
        f"{', '.join(shipped_names())}; `rescue-des scenario list`)"
    )


def listing() -> list[dict]:
    """Each shipped scenario: name, description, map format, the map folder it names and where the
    map search found it (None: not found, or a generated city)."""
    import tomllib

    from rescue_des.city.mapsearch import find_map_folder
    from rescue_des.scenario import DEFAULT_NAME, load_scenario

    rows = []
    for name in shipped_names():
        path = shipped_dir() / f"{name}.toml"
        scen = load_scenario(path)
        wanted = tomllib.loads(path.read_text(encoding="utf-8")).get("map", {}).get("path")
        found = find_map_folder(path.parent, wanted) if wanted else None
        rows.append(
            {
                "name": name,
                "description": scen.description or ("the embedded default" if name == DEFAULT_NAME else ""),
                "map": scen.map.format,
                "map_path": wanted,
                "found": None if found is None else str(found),
                "file": str(path),
            }
        )
    return rows
