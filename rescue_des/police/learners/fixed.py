"""Fixed coefficient sets: ``uniform`` (every αᵢ = 1, the papers' "α = 1"), ``expert``, and
``fixed`` (any α given from outside: a landscape row, or a learner's final α replayed unchanged).

``expert`` stands in for the MRL team's hand-tuned agent. Its values, in FEATURE_NAMES order,
and why:
- self_distance 1.5: a near path is cheap to reach, so clearing it wastes less time;
- refuge_distance 1.0: roads near refuges carry the rescued and the walking civilians;
- fire_distance 2.0: fires spread when fire brigades are late, and they grow fastest early;
- ambulances 2.5 and fire_brigades 2.5: a locked responder is idle capacity until freed;
- police 1.0: a buried police is rare and can clear nothing until rescued;
- civilians 1.5: locked or buried civilians die without access, but one per path at most;
- requests 3.0: a request is direct evidence that someone is stuck on that road.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rescue_des.police.features import N_FEATURES
from rescue_des.police.learner import CycleContext, DecisionContext, RewardContext, Update

EXPERT_ALPHA = (1.5, 1.0, 2.0, 2.5, 2.5, 1.0, 1.5, 3.0)


@dataclass
class FixedCoefficients:
    """α that never changes; the learner interface with no-op updates."""

    method: str
    alpha: np.ndarray = field(default_factory=lambda: np.ones(N_FEATURES))

    def on_decision(self, ctx: DecisionContext) -> Update | None:
        """Fixed sets do not learn."""
        return None

    def on_cycle(self, ctx: CycleContext) -> Update | None:
        return None

    def on_reward(self, ctx: RewardContext) -> Update | None:
        return None

    def state(self) -> dict:
        return {"method": self.method, "alpha": self.alpha.tolist()}

    def load(self, stored: dict) -> None:
        """``fixed`` takes the stored α; the named sets keep their own whatever was stored."""
        if self.method == "fixed":
            self.alpha = np.asarray(stored["alpha"], dtype=float).reshape(N_FEATURES)


def uniform() -> FixedCoefficients:
    return FixedCoefficients("uniform", np.ones(N_FEATURES))


def fixed(alpha) -> FixedCoefficients:
    return FixedCoefficients("fixed", np.asarray(alpha, dtype=float).reshape(N_FEATURES))


def expert() -> FixedCoefficients:
    return FixedCoefficients("expert", np.asarray(EXPERT_ALPHA, dtype=float))
