"""What every recording sink does: ``start`` once, ``__call__`` per event in order, ``close`` at the end.

The engine's bus calls a sink like a function (``events.Sink``); the two other methods frame a
run. ``meta`` is a plain dict (see ``make_meta``) so that sinks never import the scenario model::

    sinks = MultiSink([RerunSink("run.rrd"), McapSink("run.mcap")])
    sim = Simulation(scenario, seed, sinks=[sinks])
    police_humans = np.flatnonzero(sim.humans.kind == POLICE_FORCE)  # police i is human police_humans[i]
    sinks.start(make_meta(scenario, sim.seed, sim.cycles), sim.prepared, sim.humans.kind, police_humans)
    complete = False
    try:
        result = sim.run()
        complete = True
    finally:
        sinks.close(complete)
"""

from __future__ import annotations

import hashlib
import json
import re
import uuid
from collections.abc import Iterable
from typing import Any, NoReturn, Protocol, runtime_checkable

import numpy as np

import rescue_des
from rescue_des.city.prepared import PreparedCity
from rescue_des.errors import RecordingError
from rescue_des.events import Event

#: short labels per human kind (world.KIND_NAMES order), e.g. "PF 3"
KIND_LABELS = ("CIV", "FB", "PF", "AT")
#: simulated time zero in both recordings: 2026-01-01T00:00:00Z, so tools do not show 1970
EPOCH_NS = 1_767_225_600 * 1_000_000_000
META_KEYS = ("name", "seed", "version", "cycles", "cycle_seconds", "scenario")


@runtime_checkable
class RecordingSink(Protocol):
    def start(self, meta: dict, prepared: PreparedCity, human_kind: np.ndarray, police_humans: np.ndarray) -> None:
        """Once, before the first event: run metadata, the static city, who is who.

        ``human_kind`` (H,) is each human's kind (world.CIVILIAN ...); ``police_humans`` (n_police,)
        the human index of each police, so that ``police_humans[d.police_index] == d.agent``.
        """

    def __call__(self, event: Event) -> None:
        """Every event, in emission order."""

    def close(self, complete: bool) -> None:
        """Once, at the end; ``complete`` is False when the run stopped early (error, interrupt)."""


def make_meta(scenario: Any, seed: int, cycles: int | None = None) -> dict:
    """The ``meta`` dict from a ``rescue_des.scenario.Scenario`` (duck-typed: name, run, model_dump)."""
    return {
        "name": str(scenario.name),
        "seed": int(seed),
        "version": rescue_des.__version__,
        "cycles": int(scenario.run.cycles if cycles is None else cycles),
        "cycle_seconds": float(scenario.run.cycle_seconds),
        "scenario": scenario.model_dump(mode="json"),
    }


def check_meta(meta: dict) -> dict:
    missing = [k for k in META_KEYS if k not in meta]
    if missing:
        raise ValueError(f"sink meta lacks {missing}; build it with rescue_des.record.sink.make_meta(scenario, seed)")
    return meta


def recording_id(meta: dict) -> str:
    """A UUID fixed by scenario name, seed and scenario content: the same run gets the same id."""
    content = json.dumps(meta.get("scenario", {}), sort_keys=True, separators=(",", ":"), default=str)
    digest = hashlib.sha256(content.encode()).hexdigest()[:16]
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"rescue_des:{meta['name']}:{meta['seed']}:{digest}"))


class MultiSink:
    """Several sinks as one; ``close`` reaches every sink even when one of them fails.

    A sink that cannot write its file (a full disk, a vanished folder) raises
    ``RecordingError`` naming the file, one line for the user, and is then only closed quietly:
    what it wrote stays on disk without its end marker, so ``analyze`` reads it as partial."""

    def __init__(self, sinks: Iterable[RecordingSink]) -> None:
        self.sinks = list(sinks)
        self._failed: set[int] = set()

    def start(self, meta: dict, prepared: PreparedCity, human_kind: np.ndarray, police_humans: np.ndarray) -> None:
        for k, sink in enumerate(self.sinks):
            try:
                sink.start(meta, prepared, human_kind, police_humans)
            except (OSError, RuntimeError) as exc:
                self._raise_write_error(k, exc)

    def __call__(self, event: Event) -> None:
        k = 0  # one try around the loop, not one per sink: this runs for every event of a run
        try:
            for k, sink in enumerate(self.sinks):  # noqa: B007 - k names the sink that failed
                sink(event)
        except (OSError, RuntimeError) as exc:
            self._raise_write_error(k, exc)

    def close(self, complete: bool) -> None:
        """Close every sink; the first new error is raised after all are closed. A sink that
        already failed is closed quietly (its error was raised then), but one that first fails
        here, writing its footer, is an error like any other: its file has no end marker."""
        errors = []
        for k, sink in enumerate(self.sinks):
            failed_before = k in self._failed
            try:
                try:
                    sink.close(complete and not failed_before)
                except (OSError, RuntimeError) as exc:
                    self._raise_write_error(k, exc)
            except Exception as exc:
                if not (failed_before and isinstance(exc, RecordingError)):
                    errors.append(exc)
        if errors:
            raise errors[0]

    def _raise_write_error(self, k: int, exc: OSError | RuntimeError) -> NoReturn:
        """The k-th sink's failure to write its file as a ``RecordingError`` naming it; any other
        error as it was."""
        reason = (exc.strerror or str(exc)) if isinstance(exc, OSError) else write_failure(exc)
        if reason is None:  # a RuntimeError that is not the Rerun SDK's write error
            raise exc
        self._failed.add(k)
        raise RecordingError(f"cannot write ({reason})", path=_path_of(self.sinks[k])) from None


def write_failure(exc: BaseException) -> str | None:
    """The operating system's reason when ``exc`` is the Rerun SDK failing to write a file, else None."""
    text = str(exc)
    if "Failed to write" not in text and "os error" not in text:
        return None
    found = re.search(r"write: (.*?) \(os error \d+\)", text)
    return found.group(1).strip() if found else " ".join(text.split())


def _path_of(sink: Any) -> str | None:
    path = getattr(sink, "path", None)
    return None if path is None else str(path)
