"""A police learner written outside the package: a softmax (policy-gradient bandit) rule on α.

    rescue-des run --police examples/softmax_learner.py:SoftmaxLearner --cycles 60
    rescue-des learn --method examples/softmax_learner.py:SoftmaxLearner --runs 3 --out out/softmax

α = exp(θ). At each decision it keeps, by the chosen path, how that path's features differ from
the candidates' mean under softmax(V / τ), times α (∇θ log π); when the path's reward is settled,
θ moves along it by rate · min(reward, cap). So α grows for what rewarded paths had more of than
their alternatives. The police still chooses greedily on V = Σ αᵢ c_ik.
"""

from __future__ import annotations

import numpy as np

from rescue_des.police.learner import CycleContext, DecisionContext, RewardContext, Update

THETA_RANGE = (np.log(0.05), np.log(20.0))  # α in [0.05, 20], as PRL keeps it


class SoftmaxLearner:
    def __init__(self, scenario, rate: float = 0.02, temperature: float = 10.0, cap: float = 10.0) -> None:
        self.rate, self.temperature, self.cap = rate, temperature, cap
        self.theta = np.zeros(8)
        self.alpha = np.ones(8)
        self.grads: dict[int, np.ndarray] = {}  # path → ∇θ log π of the decision that chose it
        self.updates = 0

    def on_decision(self, ctx: DecisionContext) -> Update | None:
        v = ctx.candidate_values / self.temperature
        p = np.exp(v - v.max())
        mean = (p / p.sum()) @ ctx.candidate_features
        self.grads[ctx.path] = self.alpha * (ctx.features - mean) / self.temperature
        return None

    def on_cycle(self, ctx: CycleContext) -> Update | None:
        return None

    def on_reward(self, ctx: RewardContext) -> Update | None:
        grad = self.grads.pop(ctx.path, None)
        if grad is None or not ctx.reward > 0:
            return None
        before = self.alpha
        self.theta = np.clip(self.theta + self.rate * min(ctx.reward, self.cap) * grad, *THETA_RANGE)
        self.alpha, self.updates = np.exp(self.theta), self.updates + 1
        return {"alpha_before": before, "alpha_after": self.alpha, "signals": {"reward": ctx.reward}}

    def state(self) -> dict:
        return {"theta": self.theta.tolist(), "updates": self.updates, "rate": self.rate}

    def load(self, state: dict) -> None:
        self.theta = np.asarray(state.get("theta", np.log(state["alpha"])), dtype=float)
        self.alpha, self.updates = np.exp(self.theta), int(state.get("updates", 0))
