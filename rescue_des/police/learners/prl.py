"""PRL: parametric reinforcement learning of the eight path coefficients (the PRL paper, §2.2).

The action evaluation function is V(s, a) = Σₖ αₖ Pₖ(s) (§2.2.1, eq. 1; the police's
V = Σ αᵢ c_ik), αₖ = 1 at the start. When the reward R of a decision is known (§2.2.2, eq. 2,
as we read its text; the equation itself is not legible in our copy):

    Δαₖ = γ · R · sign(V) · αₖ Pₖ / V

each coefficient takes the share αₖPₖ/V of the reward that its term contributed to the value.

Choices where the paper is open, and why:
- The reward is used as it comes, in agents (requesters + agents that passed + ½ per civilian),
  as the paper's rewards were counts of agents — so γ keeps the paper's meaning: Σₖ Δαₖ = γ·R,
  a reward of one agent adds γ to Σα. It is only capped, R′ = min(R, reward_cap), so one
  crowded road (a refuge approach thirty civilians walk) cannot outweigh ten ordinary ones.
- Only R > 0 teaches (the paper's rewards are positive only); a zero, negative or non-finite R
  is no update. |V| < v_eps is no update: the shares αₖPₖ/V are undefined there.
- The shares use α and V as they were at the decision (stored with its Pₖ), so a reward settled
  after other updates still splits exactly γ·R′; the step is added to the current α.
- Decisions are kept by the path they chose, so a reward finds its own decision however late it
  is settled. The police names the path in the decision's context (``ctx.path``) when it can;
  otherwise the decision is bound to the police's target at the next ``on_cycle``, and an unbound
  last decision answers a reward for a path the learner has not seen.
- α is clipped to [alpha_floor, alpha_ceiling] so it stays finite and positive whatever comes.
- ``state()`` holds α (and the count of updates); decisions awaiting a reward are not saved —
  the engine settles every reward before a run ends, and a new run makes its own decisions.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from rescue_des.police.features import N_FEATURES
from rescue_des.police.learner import CycleContext, DecisionContext, RewardContext, Update


@dataclass
class PrlConfig:
    gamma: float = 0.05  # learning rate γ: the paper's stable choice (0.2 learns faster, riskier)
    reward_cap: float = 10.0  # R′ = min(R, reward_cap): at γ = 0.05 one reward adds at most 0.5 to Σα
    v_eps: float = 1e-6  # |V| below this: no update (the shares αₖPₖ/V are undefined)
    alpha_floor: float = 0.05  # α stays positive: a characteristic is never switched off
    alpha_ceiling: float = 20.0  # α stays finite: no characteristic outweighs the rest 400 to 1


@dataclass(frozen=True)
class Choice:
    """What a decision knew: Pₖ of the chosen path, α and V when it was chosen."""

    features: np.ndarray
    alpha: np.ndarray
    value: float
    cycle: int


def prl_step(alpha: np.ndarray, choice: Choice, reward: float, cfg: PrlConfig) -> np.ndarray:
    """Δαₖ = γ · R′ · sign(V) · αₖ Pₖ / V (eq. 2) with R′ = min(R, reward_cap), then clipped."""
    r = min(reward, cfg.reward_cap)
    delta = cfg.gamma * r * np.sign(choice.value) * choice.alpha * choice.features / choice.value
    return np.clip(alpha + np.nan_to_num(delta), cfg.alpha_floor, cfg.alpha_ceiling)


@dataclass
class Prl:
    config: PrlConfig
    alpha: np.ndarray
    chosen: dict[int, Choice] = field(default_factory=dict)  # path → the decision that chose it
    unbound: Choice | None = None  # the last decision, until its path is known
    updates: int = 0
    method: str = "prl"

    @classmethod
    def fresh(cls, config: PrlConfig | None = None) -> Prl:
        return cls(config or PrlConfig(), np.ones(N_FEATURES))

    def on_decision(self, ctx: DecisionContext) -> Update | None:
        features = np.nan_to_num(np.asarray(ctx.features, dtype=float))
        choice = Choice(features, self.alpha.copy(), float(ctx.value), int(ctx.cycle))
        self.unbound = choice
        if ctx.path is not None:
            self.chosen[int(ctx.path)], self.unbound = choice, None
        return None

    def on_cycle(self, ctx: CycleContext) -> Update | None:
        if self.unbound is not None and ctx.target is not None:
            self.chosen[int(ctx.target)], self.unbound = self.unbound, None
        return None

    def on_reward(self, ctx: RewardContext) -> Update | None:
        choice = self.chosen.pop(int(ctx.path), None)
        if choice is None:
            choice, self.unbound = self.unbound, None
        reward, parts = float(ctx.reward), ctx.parts
        if choice is None or not np.isfinite(reward) or reward <= 0:
            return None
        if not np.isfinite(choice.value) or abs(choice.value) < self.config.v_eps:
            return None
        before = self.alpha
        self.alpha = prl_step(before, choice, reward, self.config)
        self.updates += 1
        signals = {"reward": reward, "reward_used": min(reward, self.config.reward_cap), "V": choice.value}
        signals |= {str(k): float(v) for k, v in (parts or {}).items()}
        return {"alpha_before": before.copy(), "alpha_after": self.alpha.copy(), "signals": signals}

    def state(self) -> dict:
        return {
            "method": self.method,
            "alpha": self.alpha.tolist(),
            "updates": self.updates,
            "config": asdict(self.config),  # provenance only: the run's config is the one used
        }

    def load(self, stored: dict) -> None:
        """Continue from ``state()``: α and the count of updates."""
        self.alpha = np.asarray(stored["alpha"], dtype=float).reshape(N_FEATURES)
        self.updates = int(stored.get("updates", 0))
