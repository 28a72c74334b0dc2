"""The police methods: the built-in ones by name, plug-in learners by spec, one ``make_learner``.

Every place that names a police method reads it here: the command line (``--police``, ``learn
--method``), the scenario's ``[police] coefficients``, the coefficient store and the RL
environments' ``others``. Built in:

- ``uniform``, ``expert``: fixed α (``learners/fixed.py``);
- ``fixed``: an α given from outside (a landscape row, a store replayed): the Python API only;
- ``belbic``, ``prl``: the papers' learners, whose state the store carries from run to run;
- ``none``: the police stand still (they still see and report).

A plug-in learner is named by a spec, resolved when a run starts:

- ``package.module:Class``: imported as Python imports it, the current folder tried last;
- ``path/to/file.py:Class``: that file, relative to the current folder;
- ``name``: an entry point of the group ``rescue_des.learners`` that an installed package declares
  (``[project.entry-points."rescue_des.learners"] name = "package.module:Class"``).

The class must define ``on_decision``, ``on_cycle``, ``on_reward``, ``state`` and ``load``
(``police/learner.py``) and is made as ``Class(scenario)``, once per police; after it is made,
``alpha`` must be 8 finite numbers > 0. Each failure is one line naming the spec and what is
wrong. A plug-in is wrapped (``PluginLearner``): its ``method`` is its spec, as written, in the
recordings and in the coefficient store (whose ``method`` must match the run's, as for the
built-in learners), and its α and updates are checked as it runs.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import inspect
import os
import re
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rescue_des.errors import RescueDesError
from rescue_des.json_input import shown
from rescue_des.police.learner import PLUGIN_MEMBERS, LearnerError

if TYPE_CHECKING:
    import numpy as np

ENTRY_POINT_GROUP = "rescue_des.learners"
N_ALPHA = 8  # the path characteristics (police.features.N_FEATURES; not imported, to keep this light)
_IDENT = r"[A-Za-z_]\w*"
_DOTTED = rf"{_IDENT}(?:\.{_IDENT})*"
MODULE_SPEC = re.compile(rf"({_DOTTED}):({_DOTTED})")
FILE_SPEC = re.compile(rf"(.+\.py):({_DOTTED})")
ENTRY_POINT_NAME = re.compile(r"[A-Za-z0-9_][\w.+-]*")
PLUGIN_FORMS = "package.module:Class, path/to/file.py:Class, or an installed rescue_des.learners name"


class LearnerSpecError(RescueDesError, ValueError):
    """A police method that is neither built in nor a plug-in that loads (the Python API's error;
    the command line and the scenario raise their own types with the same line)."""


@dataclass(frozen=True)
class BuiltIn:
    name: str
    make: Callable[[Any], Any]  # scenario → a fresh learner
    learns: bool = False  # its store carries learner state; a chain hands it on from run to run
    offered: bool = True  # on the command line and in scenarios (fixed: the API only)
    moves: bool = True  # False: the police stand still


def _uniform(scenario):
    from rescue_des.police.learners.fixed import uniform

    return uniform()


def _expert(scenario):
    from rescue_des.police.learners.fixed import expert

    return expert()


def _fixed(scenario):
    from rescue_des.police.learners.fixed import fixed

    return fixed([1.0] * N_ALPHA)


def _belbic(scenario):
    from rescue_des.police.learners.belbic import Belbic

    return Belbic.fresh()


def _prl(scenario):
    from rescue_des.police.learners.prl import Prl, PrlConfig

    return Prl.fresh(PrlConfig(gamma=scenario.police.gamma))


BUILTINS: dict[str, BuiltIn] = {
    b.name: b
    for b in (
        BuiltIn("uniform", _uniform),
        BuiltIn("expert", _expert),
        BuiltIn("fixed", _fixed, offered=False),
        BuiltIn("belbic", _belbic, learns=True),
        BuiltIn("prl", _prl, learns=True),
        BuiltIn("none", _uniform, moves=False),  # idle police hold uniform α, never used
    )
}


def known_methods() -> tuple[str, ...]:
    """Every built-in method (what the Python API's ``police=`` takes besides plug-ins)."""
    return tuple(BUILTINS)


def offered_methods() -> tuple[str, ...]:
    """The built-in methods of ``--police`` and of a scenario's ``[police] coefficients``."""
    return tuple(b.name for b in BUILTINS.values() if b.offered)


def coefficient_methods() -> tuple[str, ...]:
    """The built-in methods a store may hold, a chain may run, the RL environments' ``others`` take."""
    return tuple(b.name for b in BUILTINS.values() if b.offered and b.moves)


def is_plugin_spec(method: Any) -> bool:
    """A plug-in spec (nothing imported): ``module:Class`` or ``file.py:Class`` by its form, or the
    name of an installed ``rescue_des.learners`` entry point."""
    if not isinstance(method, str) or method in BUILTINS:
        return False
    if ":" in method:
        return bool(MODULE_SPEC.fullmatch(method) or FILE_SPEC.fullmatch(method))
    return bool(ENTRY_POINT_NAME.fullmatch(method)) and method in installed_learners()


def learns(method: Any) -> bool:
    """The method's store carries learner state (belbic, prl, every plug-in)."""
    builtin = BUILTINS.get(method) if isinstance(method, str) else None
    return builtin.learns if builtin is not None else is_plugin_spec(method)


def is_store_method(method: Any) -> bool:
    """A coefficient store may be of this method (a plug-in's by the form of its spec)."""
    return method in coefficient_methods() or is_plugin_spec(method)


def file_label(method: str) -> str:
    """The method as it may appear in a file name (a plug-in spec holds ':' and '/')."""
    return method if method in BUILTINS else re.sub(r"[^\w.-]+", "_", method).strip("_.") or "plugin"


def installed_learners() -> dict[str, EntryPoint]:
    """The learners installed packages declare in the entry-point group ``rescue_des.learners``."""
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def _expected(allowed: tuple[str, ...]) -> str:
    installed = sorted(installed_learners())
    names = f"installed: {', '.join(installed)}" if installed else "none installed"
    return f"{', '.join(allowed)}, or a plug-in learner ({PLUGIN_FORMS}; {names})"


class _Problem(Exception):
    """Why a spec does not resolve (one line); callers raise it as their own error type."""


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _import_module(spec: str, module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        here = os.getcwd()
        missing_is_the_spec = exc.name is not None and (module == exc.name or module.startswith(exc.name + "."))
        if not missing_is_the_spec or here in sys.path or "" in sys.path:
            raise _Problem(f"{spec}: cannot import module {module!r} ({_one_line(exc)})") from None
        sys.path.append(here)  # the current folder, last: what `python -m` would find there
        importlib.invalidate_caches()
        try:
            return importlib.import_module(module)
        except ModuleNotFoundError as again:
            sys.path.remove(here)
            raise _Problem(f"{spec}: cannot import module {module!r} ({_one_line(again)})") from None
        except Exception as again:
            raise _Problem(f"{spec}: cannot import module {module!r} ({_one_line(again)})") from None
    except Exception as exc:  # the module's own code failed: a syntax error, a missing dependency
        raise _Problem(f"{spec}: cannot import module {module!r} ({_one_line(exc)})") from None


def _import_file(spec: str, file: str):
    path = Path(file).expanduser().resolve()
    if not path.is_file():
        raise _Problem(f"{spec}: {file}: {'is a folder' if path.is_dir() else 'no such file'}")
    stem = re.sub(r"\W", "_", path.stem)
    name = f"rescue_des_plugin_{stem}_{hashlib.sha1(str(path).encode()).hexdigest()[:10]}"
    if name in sys.modules:
        return sys.modules[name]
    loader_spec = importlib.util.spec_from_file_location(name, path)
    if loader_spec is None or loader_spec.loader is None:
        raise _Problem(f"{spec}: {file}: not a Python file that can be imported")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[name] = module  # before it runs: dataclasses and pickling look their module up there
    try:
        loader_spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise _Problem(f"{spec}: cannot import {file} ({_one_line(exc)})") from None
    return module


def _attribute(spec: str, module, where: str, attr: str):
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise _Problem(f"{spec}: {where} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return obj


def _check_class(spec: str, obj) -> type:
    if not isinstance(obj, type):
        raise _Problem(f"{spec}: is a {type(obj).__name__}, not a class")
    missing = [m for m in PLUGIN_MEMBERS if not callable(getattr(obj, m, None))]
    if missing:
        raise _Problem(
            f"{spec}: {obj.__name__} is not a learner: it lacks {', '.join(missing)} "
            f"(a learner defines {', '.join(PLUGIN_MEMBERS)}; see rescue_des.police.learner)"
        )
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):  # no signature to read (a class made in C): its call will tell
        return obj
    try:
        signature.bind(object())
    except TypeError:
        raise _Problem(
            f"{spec}: {obj.__name__}{signature} cannot be called as {obj.__name__}(scenario) "
            "(a plug-in is made with the run's scenario, once per police)"
        ) from None
    return obj


def _resolve(spec: str, allowed: tuple[str, ...]) -> type:
    module_spec, file_spec = MODULE_SPEC.fullmatch(spec), FILE_SPEC.fullmatch(spec)
    if file_spec:  # "learner.py:Class" is a file, never a module "py" in a package "learner"
        file, attr = file_spec.groups()
        return _check_class(spec, _attribute(spec, _import_file(spec, file), file, attr))
    if module_spec:
        module, attr = module_spec.groups()
        return _check_class(spec, _attribute(spec, _import_module(spec, module), f"module {module!r}", attr))
    if ":" in spec:
        raise _Problem(f"{spec!r} is not a plug-in spec: expected package.module:Class or path/to/file.py:Class")
    ep = installed_learners().get(spec)
    if ep is None:
        raise _Problem(f"expected {_expected(allowed)}, got {shown(spec)}")
    try:
        obj = ep.load()
    except Exception as exc:
        raise _Problem(f"{spec}: cannot load entry point {ep.value!r} ({_one_line(exc)})") from None
    return _check_class(spec, obj)


@functools.lru_cache(maxsize=64)
def _cached_class(spec: str, here: str) -> type:
    return _resolve(spec, offered_methods())


def plugin_class(spec: str) -> type:
    """The class of a plug-in spec (``_Problem`` when it does not resolve); resolved once per folder."""
    return _cached_class(spec, os.getcwd())


def check_method(
    value: Any,
    name: str,
    allowed: tuple[str, ...] | None = None,
    *,
    error: type[RescueDesError] = LearnerSpecError,
    path: str | Path | None = None,
    cli: bool = False,
) -> str:
    """``value`` if it is one of ``allowed`` (default: ``offered_methods()``) or a plug-in that
    resolves, else ``error`` with one line naming ``name``: ``'--police: expected ..., got ...'``
    (``cli``) or ``'police must be one of ..., not ...'``."""
    allowed = offered_methods() if allowed is None else allowed
    if isinstance(value, str) and value in allowed:
        return value
    if not isinstance(value, str) or value in BUILTINS or (":" not in value and not is_plugin_spec(value)):
        if cli:
            raise error(f"{name}: expected {_expected(allowed)}, got {shown(value)}", path=path)
        raise error(f"{name} must be one of {_expected(allowed)}, not {shown(value)}", path=path)
    try:
        plugin_class(value)
    except _Problem as exc:
        raise error(f"{name}: {exc}", path=path) from None
    return value


def check_scenario_method(value: str) -> str:
    """A scenario's ``[police] coefficients``, checked by its form only (a plug-in is imported when a
    run starts, not when a scenario is read): a built-in offered method, a ``module:Class`` or
    ``file.py:Class`` spec, or the name of an installed ``rescue_des.learners`` entry point."""
    allowed = offered_methods()
    if value in allowed or is_plugin_spec(value):
        return value
    raise ValueError(f"expected {_expected(allowed)}")


def method_schema() -> dict:
    """The JSON Schema of a scenario's ``[police] coefficients``: a built-in name, or a plug-in's spec."""
    module = r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*"
    plugin = rf"^(({module})|(.+\.py)):{module}$|^[A-Za-z0-9_][\w.+-]*$"
    return {"anyOf": [{"type": "string", "enum": list(offered_methods())}, {"type": "string", "pattern": plugin}]}


def make_learner(spec: str, scenario, stored: dict | None = None):
    """A learner for one police; ``stored`` is its saved state from a previous run, if any."""
    builtin = BUILTINS.get(spec)
    if builtin is not None:
        learner = builtin.make(scenario)
    else:
        try:
            cls = plugin_class(spec)
        except _Problem as exc:
            raise LearnerSpecError(f"police: {exc}") from None
        learner = PluginLearner(cls(scenario), spec)
    if stored:
        learner.load(stored)
    return learner


# ---- a plug-in as the police sees it ---------------------------------------------------------------
def _vector(spec: str, what: str, value, positive: bool = False) -> np.ndarray:
    import numpy as np

    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        a = None
    bound = "> 0" if positive else ""
    if a is None or a.shape != (N_ALPHA,) or not np.all(np.isfinite(a)) or (positive and not np.all(a > 0)):
        got = f"shape {a.shape}" if a is not None and a.shape != (N_ALPHA,) else shown(value)
        raise LearnerError(f"plug-in {spec}: {what} is {got}, expected {N_ALPHA} finite numbers {bound}".rstrip())
    return a


def _signals(spec: str, hook: str, value) -> dict[str, float]:
    import numpy as np

    if not isinstance(value, Mapping):
        raise LearnerError(f"plug-in {spec}: {hook}'s signals are {shown(value)}, expected a mapping name → number")
    out = {}
    for k, v in value.items():
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating) or not np.isfinite(v):
            raise LearnerError(f"plug-in {spec}: {hook}'s signal {k!r} is {shown(v)}, expected a finite number")
        out[str(k)] = float(v)
    return out


class PluginLearner:
    """A plug-in learner wrapped for the police: ``method`` is its spec; α and updates are checked
    (one line naming the spec and the hook), and a hook that changed α but returned None is
    recorded as an update with no signals, so every change of α is in the recordings."""

    def __init__(self, inner, spec: str) -> None:
        self.inner = inner
        self.method = spec
        self.alpha  # noqa: B018 - checked once made, before the first decision

    @property
    def alpha(self) -> np.ndarray:
        if not hasattr(self.inner, "alpha"):
            raise LearnerError(
                f"plug-in {self.method}: has no alpha (set it in its constructor: {N_ALPHA} numbers > 0)"
            )
        return _vector(self.method, "alpha", self.inner.alpha, positive=True)

    @alpha.setter
    def alpha(self, value) -> None:
        self.inner.alpha = value

    def _hook(self, hook: str, ctx):
        import numpy as np

        before = self.alpha
        out = getattr(self.inner, hook)(ctx)
        after = self.alpha
        if out is None:
            if np.array_equal(before, after):
                return None
            out = {}
        if not isinstance(out, Mapping):
            raise LearnerError(
                f"plug-in {self.method}: {hook} returned {shown(out)}, expected None or a mapping "
                "(alpha_before, alpha_after, signals; each optional)"
            )
        return {
            "alpha_before": _vector(self.method, f"{hook}'s alpha_before", out.get("alpha_before", before)),
            "alpha_after": _vector(self.method, f"{hook}'s alpha_after", out.get("alpha_after", after)),
            "signals": _signals(self.method, hook, out.get("signals", {})),
        }

    def on_decision(self, ctx):
        return self._hook("on_decision", ctx)

    def on_cycle(self, ctx):
        return self._hook("on_cycle", ctx)

    def on_reward(self, ctx):
        return self._hook("on_reward", ctx)

    def state(self) -> dict:
        state = self.inner.state()
        if not isinstance(state, Mapping):
            raise LearnerError(f"plug-in {self.method}: state() returned {shown(state)}, expected a dict")
        return {**state, "method": self.method, "alpha": self.alpha.tolist()}

    def load(self, state: dict) -> None:
        self.inner.load(dict(state))

    def __getattr__(self, name: str):  # the plug-in's own attributes, for scripts that look inside
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def __repr__(self) -> str:
        return f"PluginLearner({self.method!r}, {self.inner!r})"
