"""The ``rescue-des`` command: argument handling only; the work lives in the modules it calls.

Any ``RescueDesError`` (bad input) becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from rescue_des.errors import RescueDesError

app = typer.Typer(
    add_completion=False, no_args_is_help=True, help="Earthquake response simulator with learning police."
)
map_app = typer.Typer(no_args_is_help=True, help="Inspect and draw city maps.")
scenario_app = typer.Typer(no_args_is_help=True, help="Scenario files: schema and validation.")
app.add_typer(map_app, name="map")
app.add_typer(scenario_app, name="scenario")


def _prepared_from(target: Path | None):
    """A scenario file, a map folder, or None (the embedded default) → (scenario, prepared city, blocks)."""
    from rescue_des.city.load import load_map_dir
    from rescue_des.city.prepared import prepare_city
    from rescue_des.scenario import default_scenario, load_scenario

    if target is not None and target.is_dir():
        scenario = default_scenario()
        city = load_map_dir(target)
    else:
        from rescue_des.city.load import load_city

        scenario = load_scenario(target)
        city = load_city(scenario)
    prepared = prepare_city(city, scenario.police.free_police, seed=scenario.map.generate.seed)
    return scenario, prepared, city.initial_block_width


@map_app.command("info")
def map_info_cmd(
    target: Annotated[Path | None, typer.Argument(help="Scenario .toml or map folder (default: embedded city)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Counts and size of a map: nodes, roads, paths, buildings, population, blockades."""
    from rescue_des.city.summary import map_info

    _, prepared, blocks = _prepared_from(target)
    info = map_info(prepared, blocks)
    if as_json:
        print(json.dumps(info))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=prepared.city.name, show_header=False)
    for key, value in info.items():
        table.add_row(key, str(value))
    Console().print(table)


@map_app.command("render")
def map_render_cmd(
    target: Annotated[Path | None, typer.Argument(help="Scenario .toml or map folder (default: embedded city)")] = None,
    out: Annotated[Path, typer.Option("--out", help="PNG file to write.")] = Path("map.png"),
) -> None:
    """Draw roads by width, buildings, refuges, blocked roads and police partitions to a PNG."""
    from rescue_des.render import render_city

    scenario, prepared, blocks = _prepared_from(target)
    render_city(prepared, out, block_width=blocks, passage_width=scenario.disaster.passage_width)
    print(out)


@scenario_app.command("schema")
def scenario_schema_cmd() -> None:
    """Print the JSON Schema of scenario files."""
    from rescue_des.scenario import json_schema

    print(json_schema())


@scenario_app.command("check")
def scenario_check_cmd(file: Annotated[Path, typer.Argument(help="Scenario .toml")]) -> None:
    """Validate a scenario file and the map it names."""
    from rescue_des.city.load import load_city
    from rescue_des.scenario import load_scenario

    scenario = load_scenario(file)
    city = load_city(scenario)
    print(f"{file}: ok ({scenario.map.format} map, {city.n_buildings} buildings, {city.n_roads} roads)")


def main() -> None:
    try:
        app(standalone_mode=False)
    except RescueDesError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except typer.Abort:
        print("aborted", file=sys.stderr)
        sys.exit(130)
    except Exception as exc:  # click usage errors carry their own exit code
        import click

        if isinstance(exc, click.ClickException):
            exc.show()
            sys.exit(exc.exit_code)
        raise


if __name__ == "__main__":
    main()
