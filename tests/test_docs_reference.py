"""The generated documentation pages cannot go stale: they equal what ``bench/gen_reference.py``
makes from the code now (the scenario JSON Schema, the MCAP channel schemas, the typer app). After changing a scenario
field or a command-line option, run ``python bench/gen_reference.py`` and commit both pages."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
import typer.main

from rescue_des.cli import app

REPO = Path(__file__).resolve().parents[1]
REGENERATE = "stale: run python bench/gen_reference.py and commit the result"


@pytest.fixture(scope="module")
def gen():
    spec = importlib.util.spec_from_file_location("gen_reference", REPO / "bench" / "gen_reference.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["gen_reference"] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop("gen_reference", None)


def test_scenario_reference_is_what_the_schema_gives(gen) -> None:
    committed = (REPO / "docs" / "scenario-reference.md").read_text(encoding="utf-8")
    assert committed == gen.scenario_reference(), f"docs/scenario-reference.md is {REGENERATE}"


def test_scenario_reference_has_every_key_and_a_description_for_each(gen) -> None:
    import json

    from rescue_des.scenario import json_schema

    schema = json.loads(json_schema())
    page = gen.scenario_reference()
    models = [schema, *schema["$defs"].values()]
    for model in models:
        for key, prop in model["properties"].items():
            assert f"| `{key}` |" in page or "$ref" in prop or "$ref" in prop.get("items", {}), key
            assert prop.get("description"), f"{model.get('title', 'Scenario')}.{key} has no description="


def test_mcap_reference_is_what_the_channel_schemas_give(gen) -> None:
    committed = (REPO / "docs" / "mcap-reference.md").read_text(encoding="utf-8")
    assert committed == gen.mcap_reference(), f"docs/mcap-reference.md is {REGENERATE}"


def test_cli_options_are_what_the_typer_app_gives(gen) -> None:
    committed = (REPO / "docs" / "cli.md").read_text(encoding="utf-8")
    assert committed == gen.with_cli_reference(committed), f"the options in docs/cli.md are {REGENERATE}"


def _commands(command, path):
    yield path, command
    for name, sub in getattr(command, "commands", {}).items():
        yield from _commands(sub, [*path, name])


def test_every_command_and_option_is_in_the_cli_page() -> None:
    page = (REPO / "docs" / "cli.md").read_text(encoding="utf-8")
    for path, command in _commands(typer.main.get_command(app), ["rescue-des"]):
        if len(path) == 1 or not getattr(command, "commands", None):  # a group (`map`) is its commands
            assert f"`{' '.join(path)}`" in page, path
        for param in command.params:
            names = [param.metavar] if param.param_type_name == "argument" else param.opts + param.secondary_opts
            for name in names:
                assert f"`{name}" in page, (path, name)
