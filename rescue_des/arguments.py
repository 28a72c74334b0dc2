"""The Python API's arguments (``run``, ``engine.Simulation``), checked as the CLI checks its own.

A script that passes ``cycles=0``, ``seed=1.7`` or ``responders="some"`` gets an error naming
the argument and what it takes, not a crash inside simpy or numpy, nor a run of something else.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rescue_des.city.load import scenario_at
from rescue_des.errors import CoefficientsError
from rescue_des.json_input import is_finite, shown
from rescue_des.police.features import N_FEATURES
from rescue_des.police.registry import check_method as check_police_method
from rescue_des.police.registry import is_store_method, known_methods, learns
from rescue_des.scenario import MAX_CYCLES, MAX_SEED, Scenario

RESPONDERS = ("all", "none")
POLICE_MODES = known_methods()  # and plug-in learners' specs (police/registry.py)


def is_int(value: Any) -> bool:
    """An integer, Python's or numpy's, and not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def whole_number(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an int in ``low..high`` (numpy integers too, never a bool, float or string)."""
    if not is_int(value):
        raise TypeError(f"{name} must be a whole number from {low} to {high}, not {shown(value)}")
    if not low <= int(value) <= high:
        raise ValueError(f"{name} must be from {low} to {high}, not {shown(int(value))}")
    return int(value)


def as_scenario(scenario: Scenario | str | Path | None) -> Scenario:
    """A ``Scenario`` from itself, a TOML path or map folder (``scenario_at``, as on the command
    line), or None (the embedded default)."""
    if scenario is None or isinstance(scenario, str | Path):
        return scenario_at(scenario)
    if isinstance(scenario, Scenario):
        return scenario
    raise TypeError(
        f"scenario must be a Scenario, a path to a TOML file or map folder, or None, not {type(scenario).__name__}"
    )


def choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, not {shown(value)}")
    return value


def checked_coefficients(coefficients: Any, method: str) -> dict | None:
    """What ``coefficients=`` may be: None, a store's path, a store (or ``export_coefficients()``'s
    ``{"method", "police"}``), or one α for every police (``{"alpha": [8 numbers ≥ 0]}``, the
    landscape's fixed rows). A store must be for the run's learning method."""
    from rescue_des.police.coefficients import build_store, check_method, check_store, load_coefficients

    if coefficients is None:
        return None
    where = "coefficients="
    if isinstance(coefficients, str | Path):
        store = load_coefficients(coefficients)
        if learns(method):
            check_method(store, method, coefficients)
        return store
    if not isinstance(coefficients, dict):
        raise TypeError(f"coefficients must be a store (dict), its path or None, not {type(coefficients).__name__}")
    if learns(method) and "method" in coefficients:
        check_method(coefficients, method, where)
    if "police" in coefficients:
        if "format" in coefficients:
            check_store(coefficients, where)
        else:  # export_coefficients()'s body ("fixed" runs export theirs too): its α are what is checked
            body = dict(coefficients)
            if not is_store_method(body.get("method")):
                body["method"] = method if is_store_method(method) else "uniform"
            check_store(build_store(body), where)
        return coefficients
    alpha = coefficients.get("alpha")
    if (
        not isinstance(alpha, list | tuple)
        or len(alpha) != N_FEATURES
        or not all(is_finite(a) and a >= 0 for a in alpha)
    ):
        raise CoefficientsError(
            f"key 'alpha': is {shown(alpha)}; expected a store, or {{'alpha': [{N_FEATURES} finite numbers >= 0]}}",
            path=where,
        )
    return coefficients


def check_run(scenario: Any, seed: Any, cycles: Any, responders: Any, police: Any) -> Scenario:
    """The scenario of a run once its arguments are known good (each else a one-line error)."""
    scenario = as_scenario(scenario)
    if seed is not None:
        whole_number("seed", seed, 0, MAX_SEED)
    if cycles is not None:
        whole_number("cycles", cycles, 1, MAX_CYCLES)
    choice("responders", responders, RESPONDERS)
    if police is not None:
        check_police_method(police, "police", POLICE_MODES)
    elif responders == "all":  # the scenario's own, a plug-in perhaps: resolved before the run starts
        from rescue_des.errors import ScenarioError

        check_police_method(
            scenario.police.coefficients, "key police.coefficients", error=ScenarioError, path=scenario.source
        )
    return scenario
