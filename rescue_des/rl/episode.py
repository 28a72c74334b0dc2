"""One simulation driven decision by decision: what both environments share.

The police that a learner controls get a ``chooser`` (the hook in ``agents/police.py``) that
yields a ``Request``: the police's process waits there, ``Episode.advance`` returns, and the
learner sees the request as an observation. ``Request.answer`` schedules the event ahead of
everything else at the same instant (SimPy's own priority for resuming a stopped event), so the
simulation continues exactly as if the police had chosen without waiting: an episode whose
actions are the choices of ``run`` is ``run``, event for event (the tests compare digests).

Nothing below imports this package; it drives a ``Simulation`` and reads its state, as the
recording sinks do.
"""

from __future__ import annotations

import string
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import simpy
from gymnasium import spaces
from simpy.events import EventPriority

from rescue_des.arguments import choice, is_int
from rescue_des.atomic import check_output_file
from rescue_des.city.load import load_city
from rescue_des.city.prepared import PreparedCity, prepare_city
from rescue_des.engine import Simulation
from rescue_des.errors import RescueDesError
from rescue_des.police.features import N_FEATURES
from rescue_des.police.learner import RewardContext, Update
from rescue_des.police.learners.fixed import FixedCoefficients
from rescue_des.police.registry import check_method as check_police_method
from rescue_des.police.registry import coefficient_methods
from rescue_des.scenario import Scenario
from rescue_des.world import POLICE_FORCE

RewardMode = Literal["prl", "score", "both"]
IllegalAction = Literal["raise", "wrap"]
REWARDS: tuple[str, ...] = ("prl", "score", "both")
ILLEGAL: tuple[str, ...] = ("raise", "wrap")
FIXED_POLICE: tuple[str, ...] = coefficient_methods()  # and plug-in learners' specs (police/registry.py)
#: the most candidate rows an environment takes (a decision has at most a few hundred candidates:
#: 394 for a free police of the default city); the observation holds ``max_candidates`` × 8 floats
MAX_CANDIDATES = 10_000
#: the fields a recording path may hold, filled in for each episode
RECORDING_FIELDS = ("episode", "seed")
#: a policy for police the learner does not control: observation → candidate row
Policy = Callable[[dict[str, np.ndarray]], int]
_FIRST = EventPriority(-1)  # ahead of URGENT: what SimPy uses to resume an event stopped mid-way


class ActionError(RescueDesError, ValueError):
    """An action the environment cannot take: not a row of the action space, or a masked row."""


class EpisodeOver(RescueDesError, RuntimeError):
    """``step`` before ``reset`` or after the episode ended."""


class UnknownAgent(RescueDesError, KeyError):
    """``observation_space(agent)`` or ``action_space(agent)`` of an agent the environment does not
    have: a ``KeyError`` (what PettingZoo's default, a dict lookup, raises) with a readable message."""

    def __str__(self) -> str:  # KeyError's own would show the message in quotes
        return str(self.args[0])


@dataclass(frozen=True)
class Options:
    """A decision as a learner sees it: the candidates in rows, best under α = 1 first.

    ``rows[j]`` is the index among the police's candidates of row j, so row 0 is the path that
    α = 1 (``run --police uniform``) would choose; rows beyond ``max_candidates`` are cut.
    """

    paths: np.ndarray  # (n,) path id per row
    rows: np.ndarray  # (n,) candidate index per row
    features: np.ndarray  # (n, 8) c_ik per row
    values: np.ndarray  # (n,) V under the police's α (1 for a controlled police)
    reason: str

    @classmethod
    def of(cls, candidates: np.ndarray, features: np.ndarray, values: np.ndarray, reason: str, limit: int) -> Options:
        order = np.argsort(-values, kind="stable")[:limit]  # ties: the lower candidate first, as `choose`
        return cls(candidates[order].astype(np.int64), order, features[order], values[order], reason)

    def __len__(self) -> int:
        return len(self.rows)


class Request(simpy.Event):
    """A controlled police waiting for its choice (the event its process yields)."""

    def __init__(self, env: simpy.Environment, police: Any, options: Options) -> None:
        super().__init__(env)
        self.police = police
        self.options = options

    def answer(self, row: int) -> None:
        """Resume the police with candidate ``options.rows[row]``, before any other event of this instant."""
        self._ok = True
        self._value = int(self.options.rows[row])
        self.env.schedule(self, _FIRST)


class _Collector(FixedCoefficients):
    """α = 1 for a controlled police (so its ``Decision`` values are α = 1 values), and the
    PRL reward of every path it opened, as the engine hands it to learners."""

    def __init__(self, collect: Callable[[int, float], None]) -> None:
        super().__init__("uniform", np.ones(N_FEATURES))
        self._collect = collect

    def on_reward(self, ctx: RewardContext) -> Update | None:
        self._collect(ctx.police, float(ctx.reward))
        return None


def typed(value: Any) -> str:
    """``value`` for an error message: its repr and its type."""
    return f"{value!r} ({type(value).__name__})"


def check_police_index(police: Any, n_police: int) -> int:
    """The one police of the Gymnasium env: an index in 0..n_police-1."""
    if not is_int(police) or not 0 <= int(police) < n_police:
        raise ValueError(f"police must be an index in 0..{n_police - 1} (the scenario's police), not {typed(police)}")
    return int(police)


def check_police_list(police: Any, n_police: int) -> list[int]:
    """The police that are agents of the parallel env: distinct indices in 0..n_police-1, sorted."""
    if police is None:
        return list(range(n_police))
    expected = f"police must be distinct indices in 0..{n_police - 1} (a list such as [0, 5]; None for all)"
    if isinstance(police, str | bytes) or not (
        isinstance(police, Sequence) or (isinstance(police, np.ndarray) and police.ndim == 1)
    ):
        raise ValueError(f"{expected}, not {typed(police)}")
    items = list(police)
    if not items:
        raise ValueError(f"{expected}, not an empty {type(police).__name__}")
    for k, item in enumerate(items):
        if not is_int(item):
            raise ValueError(f"{expected}; item {k} is {typed(item)}, not an integer")
        if not 0 <= int(item) < n_police:
            raise ValueError(f"{expected}; item {k} is {int(item)}, out of range")
    chosen = [int(i) for i in items]
    twice = sorted({i for i in chosen if chosen.count(i) > 1})
    if twice:
        raise ValueError(f"{expected}, not {chosen!r}: {', '.join(map(str, twice))} more than once")
    return sorted(chosen)


def check_recording(name: str, path: Any, suffix: str) -> str | None:
    """A recording path template (``{episode}`` and ``{seed}`` filled in per episode; ``{{``, ``}}``
    for literal braces; a format spec such as ``{episode:03d}`` allowed) ending in ``suffix``."""
    if path is None:
        return None
    if not isinstance(path, str | Path):
        raise ValueError(f"{name} must be a path (str or Path) ending in {suffix}, or None, not {typed(path)}")
    template = str(path)
    fields = " and ".join(f"{{{f}}}" for f in RECORDING_FIELDS)
    where = f"{name}={template!r}"
    try:
        parsed = list(string.Formatter().parse(template))
    except ValueError as exc:  # "ep{.mcap", "ep}.mcap"
        raise ValueError(
            f"{where} is not a valid path template ({exc}); it may hold only {fields}, "
            "and {{ or }} for a literal brace"
        ) from None
    for _, field, _, _ in parsed:
        if field is not None and field not in RECORDING_FIELDS:
            what = "a positional field {}" if field == "" else f"an unknown field {{{field}}}"
            raise ValueError(f"{where} has {what}; a recording path may hold only {fields}")
    try:
        sample = template.format_map(dict.fromkeys(RECORDING_FIELDS, 0))
    except (ValueError, TypeError) as exc:  # a format spec that an integer does not take: "{seed:s}"
        raise ValueError(f"{where}: {exc}; {fields} are integers") from None
    if Path(sample).suffix.lower() != suffix:
        raise ValueError(f"{where}: expected a file name ending in {suffix}")
    return template


def check_render_mode(render_mode: Any, modes: Sequence[str]) -> None:
    """Gymnasium's ``render_mode``: None or one of ``metadata["render_modes"]``."""
    if render_mode is None or render_mode in modes:
        return
    supported = ", ".join(map(repr, modes)) if modes else "none: it draws nothing"
    raise ValueError(
        f"render_mode must be None or one of the render modes this environment supports ({supported}), "
        f"not {typed(render_mode)}; to watch an episode, record it (rerun='out/ep{{episode}}.rrd') "
        "and open it with `rescue-des view`"
    )


def position_bounds(prepared: PreparedCity) -> tuple[np.ndarray, np.ndarray]:
    """Where a human can be (nodes and buildings), a metre of margin: the ``position`` box."""
    city = prepared.city
    xy = np.vstack([city.node_xy, city.building_xy]) if len(city.building_xy) else city.node_xy
    return np.floor(xy.min(axis=0) - 1.0).astype(np.float32), np.ceil(xy.max(axis=0) + 1.0).astype(np.float32)


def observation_space(limit: int, cycles: int, bounds: tuple[np.ndarray, np.ndarray]) -> spaces.Dict:
    """One police's observation: ``limit`` candidate rows × the eight c_ik, the mask, where it is, when."""
    low, high = bounds
    return spaces.Dict(
        {
            "action_mask": spaces.Box(0, 1, (limit,), np.int8),
            "cycle": spaces.Box(0.0, float(cycles), (1,), np.float32),
            "features": spaces.Box(0.0, 10.0, (limit, N_FEATURES), np.float32),
            "position": spaces.Box(low, high, (2,), np.float32),
        }
    )


def as_row(action: Any, limit: int, who: str) -> int:
    """``action`` as a row index in [0, limit), or ``ActionError`` saying what was wrong."""
    if isinstance(action, np.ndarray) and action.shape == ():
        action = action.item()
    if isinstance(action, bool | np.bool_) or not isinstance(action, int | np.integer):
        raise ActionError(f"the action of {who} must be an integer row 0..{limit - 1}, not {action!r}")
    if not 0 <= int(action) < limit:
        raise ActionError(f"the action of {who} is {int(action)}, outside the action space 0..{limit - 1}")
    return int(action)


class Episode:
    """One run of the scenario in which the police of ``controlled`` (indices) wait for a learner."""

    def __init__(
        self,
        scenario: Scenario,
        prepared: PreparedCity,
        seed: int,
        cycles: int,
        controlled: list[int],
        others: str | Policy,
        limit: int,
        bounds: tuple[np.ndarray, np.ndarray],
        coefficients: dict | None = None,
        recording: tuple[str | Path | None, str | Path | None] = (None, None),
    ) -> None:
        mode = others if isinstance(others, str) else "uniform"
        self.sim = sim = Simulation(
            scenario, seed=seed, cycles=cycles, police=mode, prepared=prepared, coefficients=coefficients
        )
        self.limit = limit
        self.low, self.high = bounds
        self.until = sim.cycles * sim.dt + 1.0  # what Simulation.run runs to
        self.pending: dict[int, Request] = {}
        self.prl = dict.fromkeys(controlled, 0.0)
        self.result = None
        self.wall = 0.0
        self.police = {p.index: p for p in sim.police}
        for i in controlled:
            police = self.police[i]
            police.learner = _Collector(self._collect)
            police.chooser = self._ask
        if not isinstance(others, str):
            for i, police in self.police.items():
                if i not in self.prl:
                    police.chooser = self._follow(others)
        self.sinks = self._open_sinks(scenario, *recording)
        self.score_mark = self.score()

    # ---- the hook's two choosers -----------------------------------------------------------
    def _ask(self, police, candidates, features, values, reason) -> Generator[simpy.Event, int, int]:
        request = Request(self.sim.env, police, Options.of(candidates, features, values, reason, self.limit))
        self.pending[police.index] = request
        return (yield request)

    def _follow(self, policy: Policy):
        def chooser(police, candidates, features, values, reason) -> Generator[simpy.Event, int, int]:
            options = Options.of(candidates, features, values, reason, self.limit)
            row = as_row(
                policy(self.observation(police.index, options)), self.limit, f"the policy of police {police.index}"
            )
            if row >= len(options):
                raise ActionError(
                    f"the policy of police {police.index} chose row {row}, masked (it has {len(options)})"
                )
            return int(options.rows[row])
            yield  # a generator that never waits: the policy chooses at once

        return chooser

    def _collect(self, index: int, reward: float) -> None:
        if index in self.prl:
            self.prl[index] += reward

    # ---- running ---------------------------------------------------------------------------
    def advance(self) -> None:
        """Simulate until a controlled police must choose, or to the end of the run."""
        env = self.sim.env
        start = time.perf_counter()
        try:
            while not self.pending and not self.over:
                if env.peek() >= self.until:
                    self.finish()
                    return
                env.step()
        finally:
            self.wall += time.perf_counter() - start

    def answer(self, index: int, row: int) -> None:
        self.pending.pop(index).answer(row)

    def finish(self) -> None:
        """The end of the run, as ``Simulation.run`` ends it (every pending reward settled)."""
        complete = False
        try:
            result = self.sim.run()  # nothing is left before its end: it only closes the run
            result.wall_s = round(self.wall + result.wall_s, 4)  # the simulation's time, not the learner's
            self.result = result
            complete = True
        finally:
            self.close(complete)

    @property
    def over(self) -> bool:
        return self.result is not None

    def close(self, complete: bool = False) -> None:
        if self.sinks is not None:
            sinks, self.sinks = self.sinks, None
            sinks.close(complete)

    def _open_sinks(self, scenario: Scenario, rerun, mcap):
        if rerun is None and mcap is None:
            return None
        from rescue_des.record.sink import MultiSink, make_meta

        sinks = []
        if rerun is not None:
            from rescue_des.record.rerun_sink import RerunSink

            sinks.append(RerunSink(rerun))
        if mcap is not None:
            from rescue_des.record.mcap_sink import McapSink

            sinks.append(McapSink(mcap))
        multi = MultiSink(sinks)
        sim = self.sim
        police_humans = np.flatnonzero(sim.humans.kind == POLICE_FORCE)
        multi.start(
            make_meta(sim.scenario_as_run(), sim.seed, sim.cycles), sim.prepared, sim.humans.kind, police_humans
        )
        sim.bus.subscribe(multi)
        return multi

    # ---- what a learner sees ---------------------------------------------------------------
    def alive(self, index: int) -> bool:
        return bool(self.sim.world.alive[self.police[index].h])

    def score(self) -> float:
        samples = self.sim.sampler.samples
        return float(samples[-1].score) if samples else 0.0

    def observation(self, index: int, options: Options | None = None) -> dict[str, np.ndarray]:
        """Fresh arrays every call (learners keep them); an empty mask when it has nothing to choose."""
        if options is None and index in self.pending:
            options = self.pending[index].options
        features = np.zeros((self.limit, N_FEATURES), np.float32)
        mask = np.zeros(self.limit, np.int8)
        if options is not None:
            features[: len(options)] = options.features
            mask[: len(options)] = 1
        sim = self.sim
        xy = sim.humans.xy_of(self.police[index].h, sim.now)
        return {
            "action_mask": mask,
            "cycle": np.array([min(sim.cycle, sim.cycles)], np.float32),
            "features": features,
            "position": np.clip(np.asarray(xy, np.float32), self.low, self.high),
        }

    def info(self, index: int) -> dict[str, Any]:
        request = self.pending.get(index)
        options = request.options if request is not None else None
        return {
            "acting": request is not None,
            "candidates": options.paths.tolist() if options is not None else [],
            "reason": options.reason if options is not None else "",
            "cycle": int(min(self.sim.cycle, self.sim.cycles)),
            "score": self.score(),
        }

    def take_rewards(self, mode: str) -> tuple[dict[int, float], dict[int, float], float]:
        """(PRL reward per controlled police, its reward under ``mode``, the score change) since the last call."""
        now = self.score()
        delta, self.score_mark = now - self.score_mark, now
        prl, self.prl = self.prl, dict.fromkeys(self.prl, 0.0)
        total = {i: (r if mode != "score" else 0.0) + (delta if mode != "prl" else 0.0) for i, r in prl.items()}
        return prl, total, delta


def prepare(scenario: Scenario) -> PreparedCity:
    """The city of a scenario, built once per environment (it is the same for every seed)."""
    return prepare_city(load_city(scenario), scenario.police.free_police, seed=scenario.map.generate.seed)


def check_common(
    scenario: Scenario, cycles: int | None, reward: str, limit: int, illegal: str, others: str | Policy
) -> tuple[int, int]:
    """Validate the arguments both environments share; returns (cycles, max_candidates) as ints."""
    choice("reward", reward, REWARDS)
    choice("illegal_action", illegal, ILLEGAL)
    if isinstance(others, str):
        check_police_method(others, "others", FIXED_POLICE)
    elif not callable(others):
        raise TypeError(f"others must be one of {', '.join(FIXED_POLICE)} or a policy callable(obs) -> row")
    if not is_int(limit) or not 1 <= int(limit) <= MAX_CANDIDATES:
        raise ValueError(
            f"max_candidates must be an integer in 1..{MAX_CANDIDATES} (a decision has at most a few hundred "
            f"candidates), not {typed(limit)}"
        )
    n = scenario.run.cycles if cycles is None else cycles
    if not is_int(n) or int(n) <= scenario.run.agents_start_cycle:
        raise ValueError(
            f"cycles must be an integer above run.agents_start_cycle = {scenario.run.agents_start_cycle} "
            f"(the police first choose then), not {typed(n)}"
        )
    return int(n), int(limit)


def check_seed(seed: Any) -> int | None:
    if seed is None:
        return None
    if not is_int(seed) or int(seed) < 0:
        raise ValueError(f"seed must be a non-negative integer or None, not {typed(seed)}")
    return int(seed)


def recording_paths(
    rerun: str | Path | None, mcap: str | Path | None, episode: int, seed: int
) -> tuple[str | None, str | None]:
    """``{episode}`` and ``{seed}`` in a recording path (checked by ``check_recording``) are filled
    in; without them each episode overwrites. ``OutputError`` if a path cannot be written."""

    def fill(path, name, suffix):
        if path is None:
            return None
        filled = str(path).format_map({"episode": episode, "seed": seed})
        return str(check_output_file(filled, name, suffix))

    return fill(rerun, "rerun", ".rrd"), fill(mcap, "mcap", ".mcap")
