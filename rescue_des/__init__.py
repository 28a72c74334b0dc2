"""rescue_des: a fast, reproducible discrete-event simulator of earthquake response."""

from __future__ import annotations

__version__ = "0.1.0"

from rescue_des.result import RunResult  # noqa: E402
from rescue_des.runner import run  # noqa: E402
from rescue_des.scenario import Scenario, load_scenario  # noqa: E402

__all__ = ["RunResult", "Scenario", "__version__", "load_scenario", "run"]
