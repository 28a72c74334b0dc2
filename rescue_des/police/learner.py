"""What a police learner is: the ``Learner`` protocol and the contexts the police hands it.

A learner owns the police's coefficients α (``V = Σ αᵢ c_ik`` chooses the path) and may change
them at three moments, each with a frozen context that carries everything it may know:

- ``on_decision(DecisionContext)``: the police chose a path (its features, index, value, α);
- ``on_cycle(CycleContext)``: a police cycle began (the blockade reports heard so far, the
  police's own score estimate, its current target);
- ``on_reward(RewardContext)``: the reward of a path it opened is settled (the reward accounting
  pays a path ``REWARD_HORIZON_CYCLES`` after it opened, from the traffic it let through).

The learner never sees the police or the simulation: what it learns from is in the contexts, so
a learner written outside the package (``police/registry.py``: ``--police package.module:Class``)
is tested with contexts made by hand. Each hook returns an ``Update`` when α changed, None
otherwise; the police records every update as a ``CoefficientUpdate`` event (Rerun, MCAP,
``analyze``). ``state()`` is what the coefficient store keeps of the learner between runs,
``load()`` continues from it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Protocol, TypedDict, runtime_checkable

from rescue_des.errors import RescueDesError

if TYPE_CHECKING:  # a scenario's check reads the registry: no numpy for that
    import numpy as np


class LearnerError(RescueDesError):
    """A plug-in learner broke the protocol during a run (an α or an update of the wrong shape)."""


class Update(TypedDict, total=False):
    """A change of α, as the police records it (``CoefficientUpdate``): α before and after, and the
    learning signals that made it (name → number: a reward, BELBIC's ``EC``, ...)."""

    alpha_before: np.ndarray
    alpha_after: np.ndarray
    signals: Mapping[str, float]


@dataclass(frozen=True)
class DecisionContext:
    """A decision of the police: the chosen candidate and, for rules that want them, all the others.
    The police fills every field; the defaults only make contexts short to write in a test."""

    features: np.ndarray  # (8,) c_ik of the chosen candidate, read-only
    chosen: int  # its index among the candidates
    value: float  # its V = Σ αᵢ c_ik
    cycle: int
    path: int | None = None  # the path it chose (None: bind the decision to the target at the next cycle)
    alpha: np.ndarray | None = None  # (8,) the α the decision used, read-only
    police: int = 0  # the police's index
    candidate_features: np.ndarray | None = None  # (K, 8) c of every candidate, read-only
    candidate_values: np.ndarray | None = None  # (K,) V of every candidate, read-only
    candidate_paths: np.ndarray | None = None  # (K,) the path of every candidate


@dataclass(frozen=True)
class CycleContext:
    """A police cycle: what the police knows of its own situation, from its belief alone."""

    cycle: int
    target: int | None = None  # the path it is working on (None between paths)
    reports: Mapping[int, int] = field(default_factory=dict)  # cycle → blockades reported to it (read-only)
    police: int = 0
    estimate: Callable[[], float] = field(default=lambda: 0.0, repr=False, compare=False)

    @cached_property
    def score(self) -> float:
        """The police's estimate of the legacy score from its belief (BELBIC's "Score"): computed
        when first read, so a rule that never reads it costs nothing; read it during the call."""
        return float(self.estimate())

    def reports_in(self, cycle: int) -> int:
        """Blockades other agents reported to the police in ``cycle`` (BELBIC's Cr)."""
        return int(self.reports.get(cycle, 0))


@dataclass(frozen=True)
class RewardContext:
    """The settled reward of a path the police opened (the PRL paper, §4.1; docs/model.md, Learning)."""

    path: int
    reward: float  # requesters + agents that passed + ½ per civilian that passed
    parts: Mapping[str, float] = field(default_factory=dict)  # requesters, agents_passed, civilians_passed
    cycle: int = 0  # the cycle it is settled in
    opened_cycle: int = 0  # the cycle the police opened the path in
    police: int = 0


@runtime_checkable
class Learner(Protocol):
    """A police learner. ``method`` names it in the store and the recordings (a plug-in's is the
    spec it was given, set by the registry); ``alpha`` is the (8,) array of positive α."""

    method: str
    alpha: np.ndarray

    def on_decision(self, ctx: DecisionContext) -> Update | None: ...

    def on_cycle(self, ctx: CycleContext) -> Update | None: ...

    def on_reward(self, ctx: RewardContext) -> Update | None: ...

    def state(self) -> dict: ...

    def load(self, state: dict) -> None: ...


#: what a plug-in class must define (``method`` it need not: the registry names it by its spec)
PLUGIN_MEMBERS = ("on_decision", "on_cycle", "on_reward", "state", "load")
