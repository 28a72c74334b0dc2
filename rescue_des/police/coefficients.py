"""The persisted coefficient store: the police's α and learner state, carried from run to run.

A store is human-readable JSON (indent 2, sorted keys)::

    {"format": "rescue_des.coefficients", "version": 1, "method": "prl",
     "feature_names": ["self_distance", ...],
     "police": {"0": {"method": "prl", "alpha": [8 numbers], ...learner state...}, ...},
     "run": {...optional provenance: scenario, seed, score...}}

``police`` is keyed by police index, as ``Simulation.export_coefficients()`` returns it; a
police the store lacks starts fresh. A plug-in learner's store has its spec as ``method``
(``package.module:Class``, police/registry.py) and whatever its ``state()`` returns beside α,
JSON-ready; only α is checked here, the rest is the plug-in's to read back in ``load``. Saving
is atomic: the JSON goes to a temporary file in the same folder, is fsynced, and replaces the old
store with ``os.replace`` — a crash leaves the old store or the new one, never half of either.
Every bad input raises ``CoefficientsError`` with one line naming the file and the key: the
learner state too (``check_store`` checks every field a built-in learner's ``load`` reads back),
and a file that is not a store at all (a device, a pipe, a file of more than
``json_input.MAX_JSON_BYTES``, JSON nested too deeply or with an integer too long to read).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from rescue_des.atomic import write_text_atomic
from rescue_des.errors import CoefficientsError, read_input
from rescue_des.json_input import MAX_JSON_BYTES, is_finite, read_json, shown
from rescue_des.police.features import FEATURE_NAMES, N_FEATURES
from rescue_des.police.learners.belbic import CHOSEN_RANGE, EP_WINDOW
from rescue_des.police.registry import BUILTINS, coefficient_methods, is_store_method

FORMAT = "rescue_des.coefficients"
VERSION = 1
METHODS = coefficient_methods()  # the built-in ones; a plug-in's store is of its spec (police.registry)
LEARNING = tuple(m for m in METHODS if BUILTINS[m].learns)  # built-in methods whose store carries learner state
MATRICES = {"belbic": ("G_a", "G_o")}  # learner state that must be (8, 3) finite numbers
MAX_COUNT = 2**53  # cycles and counts: exact as floats, so ∂²Ep/∂t² of stored cycles cannot overflow


def _is(data: dict, key: str) -> str:
    """'is 3' for a key that is there, 'is missing' for one that is not (rather than 'is None')."""
    return f"is {shown(data[key])}" if key in data else "is missing"


def build_store(data: dict, run: dict | None = None) -> dict:
    """The store for ``export_coefficients()``'s ``{"method", "police"}`` (a store passes through)."""
    store = {
        "format": FORMAT,
        "version": VERSION,
        "method": data.get("method"),
        "feature_names": list(FEATURE_NAMES),
        "police": data.get("police"),
    }
    provenance = run if run is not None else data.get("run")
    if provenance is not None:
        store["run"] = provenance
    return store


def check_store(store, path: str | Path) -> dict:
    """``store`` if it is a valid coefficient store, else ``CoefficientsError`` naming the key."""

    def fail(key: str, message: str):
        raise CoefficientsError(f"key {key!r}: {message}", path=path)

    if not isinstance(store, dict):
        raise CoefficientsError(f"expected a JSON object at the top, got {type(store).__name__}", path=path)
    if store.get("format") != FORMAT:
        fail("format", f"{_is(store, 'format')}, expected {FORMAT!r} (not a coefficient store)")
    if store.get("version") != VERSION:
        fail("version", f"{_is(store, 'version')}, this build reads version {VERSION}")
    method = store.get("method")
    if not is_store_method(method):
        fail("method", f"{_is(store, 'method')}, expected one of {', '.join(METHODS)} or a plug-in learner's spec")
    if store.get("feature_names", list(FEATURE_NAMES)) != list(FEATURE_NAMES):
        fail("feature_names", f"do not match this build's {N_FEATURES} features ({', '.join(FEATURE_NAMES)})")
    police = store.get("police")
    if not isinstance(police, dict):
        fail("police", f"{_is(store, 'police')}, expected an object keyed by police index")
    for index, entry in police.items():
        key = f"police.{index}"
        if not (isinstance(index, str) and index.isdigit()):
            fail(key, "police keys are police indices: '0', '1', ...")
        if not isinstance(entry, dict):
            fail(key, f"is {shown(entry)}, expected an object with 'alpha'")
        if entry.get("method", method) != method:
            fail(f"{key}.method", f"is {shown(entry.get('method'))} but the store's method is {method!r}")
        alpha = entry.get("alpha")
        if not isinstance(alpha, list):
            fail(f"{key}.alpha", f"{_is(entry, 'alpha')}, expected a list of {N_FEATURES} numbers")
        if len(alpha) != N_FEATURES:
            fail(f"{key}.alpha", f"has {len(alpha)} values, expected {N_FEATURES} (one per feature)")
        for i, a in enumerate(alpha):
            if not is_finite(a) or a <= 0:
                fail(f"{key}.alpha[{i}]", f"is {shown(a)}; every α must be a finite number > 0")
        for name in MATRICES.get(method, ()):
            if name in entry and not _is_matrix(entry[name]):
                fail(f"{key}.{name}", f"expected {N_FEATURES} rows of 3 finite numbers")
        if method == "belbic":
            _check_belbic(entry, key, fail)
        if method in LEARNING:
            _check_integer(entry, "updates", key, fail, 0, 0)
    return store


def _is_matrix(rows) -> bool:
    return (
        isinstance(rows, list)
        and len(rows) == N_FEATURES
        and all(isinstance(r, list) and len(r) == 3 and all(is_finite(x) for x in r) for r in rows)
    )


def _check_number(entry: dict, name: str, key: str, fail, default: float, minimum: float | None = None) -> float:
    """``entry[name]`` (``default`` when missing) if it is a finite number, at least ``minimum``."""
    value = entry.get(name, default)
    if not is_finite(value) or (minimum is not None and value < minimum):
        bound = "" if minimum is None else f" >= {minimum:g}"
        fail(f"{key}.{name}", f"is {shown(value)}, expected a finite number{bound}")
    return value


def _check_integer(entry: dict, name: str, key: str, fail, default: int, minimum: int) -> int:
    """``entry[name]`` (``default`` when missing) if it is an integer from ``minimum`` to ``MAX_COUNT``."""
    value = entry.get(name, default)
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= MAX_COUNT:
        fail(f"{key}.{name}", f"is {shown(value)}, expected an integer from {minimum} to 2**53")
    return value


def _check_list(entry: dict, name: str, key: str, fail) -> list:
    """``entry[name]`` (``[]`` when missing) if it is a list of at most ``EP_WINDOW`` values."""
    value = entry.get(name, [])
    if not isinstance(value, list):
        fail(f"{key}.{name}", f"is {shown(value)}, expected a list of at most {EP_WINDOW} values")
    if len(value) > EP_WINDOW:
        fail(f"{key}.{name}", f"has {len(value)} values, expected at most {EP_WINDOW} (the last Ep samples)")
    return value


def _check_belbic(entry: dict, key: str, fail) -> None:
    """Every field ``Belbic.load`` reads back besides α and the gains (checked by the caller)."""
    _check_number(entry, "Pr", key, fail, 0.0, 0.0)  # β·Pr + Cr of report counts: never negative
    _check_number(entry, "value", key, fail, 0.0)
    last_cycle = _check_integer(entry, "last_cycle", key, fail, -1, -1)
    _check_integer(entry, "folded", key, fail, -1, -1)  # the first cycle still to fold is folded + 1
    ep, ep_cycles = _check_list(entry, "ep", key, fail), _check_list(entry, "ep_cycles", key, fail)
    for i, x in enumerate(ep):
        if not is_finite(x):
            fail(f"{key}.ep[{i}]", f"is {shown(x)}, expected a finite number")
    for i, t in enumerate(ep_cycles):
        if isinstance(t, bool) or not isinstance(t, int) or abs(t) > MAX_COUNT:
            fail(f"{key}.ep_cycles[{i}]", f"is {shown(t)}, expected an integer cycle (at most 2**53)")
        if i and t <= ep_cycles[i - 1]:  # ∂²Ep/∂t² divides by their differences
            fail(f"{key}.ep_cycles[{i}]", f"is {t}, expected a cycle after {ep_cycles[i - 1]} (increasing)")
        if t > last_cycle:
            fail(f"{key}.ep_cycles[{i}]", f"is {t}, expected a cycle no later than last_cycle {last_cycle}")
    if len(ep) != len(ep_cycles):
        fail(f"{key}.ep_cycles", f"has {len(ep_cycles)} values but 'ep' has {len(ep)}: one cycle per Ep sample")
    chosen = entry.get("chosen")
    if chosen is not None:
        low, high = CHOSEN_RANGE
        if not isinstance(chosen, list) or len(chosen) != N_FEATURES:
            got = f"has {len(chosen)} values" if isinstance(chosen, list) else f"is {shown(chosen)}"
            fail(f"{key}.chosen", f"{got}, expected null or a list of {N_FEATURES} numbers (one per feature)")
        for i, c in enumerate(chosen):
            if not is_finite(c) or not low <= c <= high:
                fail(f"{key}.chosen[{i}]", f"is {shown(c)}, expected a finite number in [{low:g}, {high:g}]")


def check_method(data: dict, method: str, path: str | Path | None = None) -> None:
    """The store must be for ``method``: a ``prl`` store cannot start a ``belbic`` run."""
    stored = data.get("method")
    if stored != method:
        raise CoefficientsError(
            f"key 'method': the store holds {shown(stored)} coefficients but the run asks for {method!r}", path=path
        )
    for index, entry in (data.get("police") or {}).items():
        if isinstance(entry, dict) and entry.get("method", method) != method:
            raise CoefficientsError(
                f"key 'police.{index}.method': is {shown(entry.get('method'))} but the run asks for {method!r}",
                path=path,
            )


def load_coefficients(path: str | Path) -> dict:
    """The checked store at ``path``."""
    path = Path(path)
    if not os.path.exists(path):
        raise CoefficientsError("coefficient store not found (it is written at the end of a run)", path=path)
    raw = read_input(path, CoefficientsError, max_bytes=MAX_JSON_BYTES)
    store = read_json(raw, CoefficientsError, path, "a store is a few levels deep")
    return check_store(store, path)


def save_coefficients(path: str | Path, data: dict, run: dict | None = None) -> Path:
    """Write ``data`` (``export_coefficients()`` or a store) atomically; returns the path."""
    path = Path(path)
    store = check_store(build_store(data, run), path)
    try:
        text = json.dumps(store, indent=2, sort_keys=True, allow_nan=False) + "\n"
    except (TypeError, ValueError) as e:
        raise CoefficientsError(
            f"key 'police': learner state is not finite, JSON-ready data ({e})", path=path
        ) from None
    return write_text_atomic(path, text)
