"""rescue_des: a fast, reproducible discrete-event simulator of earthquake response."""

from __future__ import annotations

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing (15 ms of the command's start-up)

__all__ = ["RunResult", "Scenario", "__version__", "load_scenario", "run"]

if TYPE_CHECKING:
    from rescue_des.result import RunResult
    from rescue_des.runner import run
    from rescue_des.scenario import Scenario, load_scenario

    __version__: str

#: imported on first use: ``import rescue_des`` (and so ``import rescue_des.hazards.fire``) loads
#: no engine, and the command line starts with its own Ctrl-C handling in place (``cli``) rather
#: than half a second into the engine
_LAZY = {
    "RunResult": "rescue_des.result",
    "run": "rescue_des.runner",
    "Scenario": "rescue_des.scenario",
    "load_scenario": "rescue_des.scenario",
}


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rescue_des")  # the one source is pyproject.toml
    except PackageNotFoundError:  # a source tree that was never installed
        return "0+unknown"


def __getattr__(name: str):
    if name == "__version__":
        value = _version()
    elif name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
    else:
        raise AttributeError(f"module 'rescue_des' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
