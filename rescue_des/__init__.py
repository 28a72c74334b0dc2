"""rescue_des: a fast, reproducible discrete-event simulator of earthquake response."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from rescue_des.result import RunResult
from rescue_des.runner import run
from rescue_des.scenario import Scenario, load_scenario

try:
    __version__ = version("rescue_des")  # the one source is pyproject.toml
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["RunResult", "Scenario", "__version__", "load_scenario", "run"]
