"""rescue_des: a fast, reproducible discrete-event simulator of earthquake response."""

from __future__ import annotations

__version__ = "0.1.0"

from rescue_des.result import RunResult
from rescue_des.runner import run
from rescue_des.scenario import Scenario, load_scenario

__all__ = ["RunResult", "Scenario", "__version__", "load_scenario", "run"]
