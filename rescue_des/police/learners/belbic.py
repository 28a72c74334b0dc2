"""BELBIC: brain emotional learning of the eight path coefficients (the BELBIC paper, eqs. 2–9).

One emotional unit per coefficient αᵢ, fed the sensory input of the last decision (eq. 9) and
the emotional cue EC of the police's own cycles (eqs. 7–8); equations 2–6 learn the gains and
give the output MOᵢ, and MOᵢ moves αᵢ. Once per police cycle, in this order:

    Pr ← β·Pr + Cr                          (7)  Cr: blockades reported to it in a cycle
    Ep = η·Score − Pr                       (7)  Score: the police's own belief-based score
    EC = −γ·∂²Ep/∂t²                        (8)  second difference of the last three Ep
    SI(i) = [αᵢ, αᵢ·c_ik, V(k)] / scale     (9)  k the chosen path (see ``sensory_input``)
    A = G_a·SI,  O = G_o·SI,  MO = A − O    (4, 5, 6)
    ΔG_a = k₁·max(0, EC − A)·SI             (2)
    ΔG_o = k₂·(MO − EC)·SI                  (3)
    αᵢ ← clip(αᵢ·exp(−λ·MOᵢ·c_ik/10))        the output sets α (the paper leaves how open)

Choices where the paper is open, and why:
- EC is stress (the paper: "the emotional cue ... is defined as stress"; the minus of eq. 8 makes
  a worsening Ep a positive cue). The model output MO learns to predict that stress from the
  sensory input, so a coefficient whose chosen paths are followed by stress shrinks and one
  followed by relief (EC < 0: Ep improving faster) grows.
- The step of αᵢ is weighted by c_ik/10, its share in the chosen path: only the coefficients that
  contributed to the choice are credited, and a characteristic that is always 0 keeps its α —
  as the paper's Fig. 3 shows for the police coefficient on a map with no buried police.
- The step is multiplicative (α stays positive without a floor doing the work) and capped at
  ``max_log_step`` per cycle; α is then clipped to [alpha_floor, alpha_ceiling].
- SI is divided by max α (first two inputs) and by 10·Σα (V): every input lies in [0, 1], so
  |SI|² ≤ 3 and k·|SI|² < 2 keeps eqs. 2–3 stable for k < 2/3, and the rule is blind to a common
  factor on α, which the greedy choice ignores too.
- Cr of a cycle is folded into Pr once that cycle is over (the police is not called every
  cycle while it walks; no report is lost, and reports heard late in a cycle still count).
- ∂²Ep/∂t² over the police's own calls, in cycles: the three-point formula for uneven steps,
  which is the plain second difference Ep₂ − 2Ep₁ + Ep₀ when the calls are a cycle apart.
- |EC| is capped at ``ec_clip`` so one freak cycle cannot swamp the gains.
- k₁ < k₂: the amygdala only ever learns upward (the max of eq. 2), so with fresh gains MO
  over-reacts to stress; a slower amygdala halves that early bias, which would otherwise shrink
  whatever characteristic is always present (the distances) for no reason but novelty.
- Runs chain: ``state()`` holds α, G_a, G_o, Pr, the last Ep samples and the last decision, so a
  state restored mid-run continues exactly. α and the gains carry over to the next run (the
  paper: α saved at the end of a run are the start of the next; the gains are what was learned
  about them). Pr, the Ep window and the last decision restart when the cycle count goes back —
  a new run — since its Score starts again from everyone alive and a second difference across
  the seam would be a spurious shock.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from rescue_des.police.features import N_FEATURES
from rescue_des.police.learner import CycleContext, DecisionContext, RewardContext, Update

EP_WINDOW = 3  # the last Ep samples kept: three make the second difference of the emotional cue
CHOSEN_RANGE = (0.0, 10.0)  # the c_ik of the last decision, clipped to the features' range

N_INPUTS = 3  # SI(i) = [αᵢ, αᵢ c_ik, V(k)]


@dataclass
class BelbicConfig:
    k1: float = 0.1  # amygdala step (eq. 2); below k2: it learns one way only, a faster one biases MO to stress
    k2: float = 0.2  # orbitofrontal step (eq. 3); k < 2/3 keeps eqs. 2–3 stable with |SI|² ≤ 3
    eta: float = 1.0  # weight of Score in Ep (eq. 7): one person alive is worth one reported blockade
    beta: float = 0.8  # discount of past reports in Pr (eq. 7), < 1: a report weighs for ~5 cycles
    gamma: float = 0.5  # EC = −γ ∂²Ep/∂t² (eq. 8): brings a typical cue to O(1)
    ec_clip: float = 5.0  # |EC| cap: a burst of reports in one cycle cannot swamp the gains
    alpha_rate: float = 0.05  # λ: log-step of αᵢ per unit of MOᵢ·c_ik/10; α moves ~20 % in 5 runs, not to the floor
    max_log_step: float = 0.05  # cap on |Δ log αᵢ| per cycle: at most ×1.05 a cycle
    alpha_floor: float = 0.05  # α stays positive: a characteristic is never switched off
    alpha_ceiling: float = 20.0  # α stays finite: no characteristic outweighs the rest 400 to 1


def sensory_input(alpha: np.ndarray, c: np.ndarray, value: float) -> np.ndarray:
    """SI (8, 3), eq. 9, scaled into [0, 1]: [αᵢ/max α, αᵢ c_ik/(10 max α), V/(10 Σα)]."""
    top = float(alpha.max())
    v = np.nan_to_num(value / (10.0 * float(alpha.sum())), nan=0.0, posinf=1.0, neginf=0.0)
    return np.column_stack([alpha / top, alpha * c / (10.0 * top), np.full(len(alpha), np.clip(v, 0.0, 1.0))])


def belbic_step(G_a: np.ndarray, G_o: np.ndarray, SI: np.ndarray, EC: float, k1: float, k2: float):
    """One step of every emotional unit: outputs from the current gains, then the gains' update."""
    A = (G_a * SI).sum(axis=1)  # eq. 4
    O = (G_o * SI).sum(axis=1)  # noqa: E741 - eq. 5, the paper's name
    MO = A - O  # eq. 6
    G_a_next = G_a + k1 * np.maximum(0.0, EC - A)[:, None] * SI  # eq. 2
    G_o_next = G_o + k2 * (MO - EC)[:, None] * SI  # eq. 3
    return A, O, MO, G_a_next, G_o_next


def second_derivative(ep: list[float], t: list[float]) -> float:
    """∂²Ep/∂t² from the last three samples; Ep₂ − 2Ep₁ + Ep₀ when they are one cycle apart."""
    (e0, e1, e2), (t0, t1, t2) = ep[-EP_WINDOW:], t[-EP_WINDOW:]
    return 2.0 * ((e2 - e1) / (t2 - t1) - (e1 - e0) / (t1 - t0)) / (t2 - t0)


def alpha_from_output(alpha: np.ndarray, MO: np.ndarray, c: np.ndarray, cfg: BelbicConfig) -> np.ndarray:
    """αᵢ ← clip(αᵢ·exp(−λ MOᵢ c_ik/10)): predicted stress shrinks, predicted relief grows α."""
    step = np.clip(np.nan_to_num(-cfg.alpha_rate * MO * c / 10.0), -cfg.max_log_step, cfg.max_log_step)
    return np.clip(alpha * np.exp(step), cfg.alpha_floor, cfg.alpha_ceiling)


@dataclass
class Belbic:
    config: BelbicConfig
    alpha: np.ndarray
    G_a: np.ndarray  # (8, 3) amygdala gains
    G_o: np.ndarray  # (8, 3) orbitofrontal gains
    Pr: float = 0.0
    ep: list[float] = field(default_factory=list)  # the last three Ep
    ep_cycles: list[int] = field(default_factory=list)
    last_cycle: int = -1  # the last cycle seen by on_cycle
    folded: int = -1  # reports of every cycle up to this one are in Pr
    chosen: np.ndarray | None = None  # c_ik of the last decision
    value: float = 0.0  # V(k) of the last decision
    updates: int = 0
    method: str = "belbic"

    @classmethod
    def fresh(cls, config: BelbicConfig | None = None) -> Belbic:
        zeros = np.zeros((N_FEATURES, N_INPUTS))
        return cls(config or BelbicConfig(), np.ones(N_FEATURES), zeros.copy(), zeros.copy())

    def on_decision(self, ctx: DecisionContext) -> Update | None:
        self.chosen = np.clip(np.nan_to_num(np.asarray(ctx.features, dtype=float)), *CHOSEN_RANGE)
        self.value = float(np.nan_to_num(ctx.value))
        return None

    def on_cycle(self, ctx: CycleContext) -> Update | None:
        cycle = ctx.cycle
        if cycle < self.last_cycle:  # a new run: see the module docstring
            self.Pr, self.ep, self.ep_cycles, self.folded, self.chosen = 0.0, [], [], -1, None
        if cycle == self.last_cycle:
            return None
        self.last_cycle = cycle
        cfg = self.config
        cr = 0.0
        for past in range(self.folded + 1, cycle):  # eq. 7, a completed cycle at a time
            cr_c = float(ctx.reports_in(past))
            self.Pr = cfg.beta * self.Pr + cr_c
            cr += cr_c
        self.folded = max(self.folded, cycle - 1)
        score = ctx.score
        ep = cfg.eta * score - self.Pr  # eq. 7
        self.ep, self.ep_cycles = [*self.ep, ep][-EP_WINDOW:], [*self.ep_cycles, cycle][-EP_WINDOW:]
        if len(self.ep) < 3 or self.chosen is None:
            return None
        EC = float(np.clip(-cfg.gamma * second_derivative(self.ep, self.ep_cycles), -cfg.ec_clip, cfg.ec_clip))  # eq. 8
        if not np.isfinite(EC):
            return None
        SI = sensory_input(self.alpha, self.chosen, self.value)  # eq. 9
        A, O, MO, G_a, G_o = belbic_step(self.G_a, self.G_o, SI, EC, cfg.k1, cfg.k2)  # noqa: E741 - eqs. 2–6
        if not (np.all(np.isfinite(G_a)) and np.all(np.isfinite(G_o))):
            return None
        before = self.alpha
        self.G_a, self.G_o = G_a, G_o
        self.alpha = alpha_from_output(before, MO, self.chosen, cfg)
        self.updates += 1
        signals = {"EC": EC, "Ep": ep, "Pr": self.Pr, "Cr": cr, "Score": score}
        signals |= {"A": float(A.mean()), "O": float(O.mean()), "MO": float(MO.mean())}
        return {"alpha_before": before.copy(), "alpha_after": self.alpha.copy(), "signals": signals}

    def on_reward(self, ctx: RewardContext) -> Update | None:
        """BELBIC learns from its emotional cue, not from the reward of a path."""
        return None

    def state(self) -> dict:
        return {
            "method": self.method,
            "alpha": self.alpha.tolist(),
            "G_a": self.G_a.tolist(),
            "G_o": self.G_o.tolist(),
            "Pr": self.Pr,
            "ep": list(self.ep),
            "ep_cycles": list(self.ep_cycles),
            "last_cycle": self.last_cycle,
            "folded": self.folded,
            "chosen": None if self.chosen is None else self.chosen.tolist(),
            "value": self.value,
            "updates": self.updates,
            "config": asdict(self.config),  # provenance only: the run's config is the one used
        }

    def load(self, stored: dict) -> None:
        """Continue from ``state()``; keys a store lacks keep their fresh values."""
        shape = (N_FEATURES, N_INPUTS)
        self.alpha = np.asarray(stored["alpha"], dtype=float).reshape(N_FEATURES)
        self.G_a = np.asarray(stored.get("G_a", np.zeros(shape)), dtype=float).reshape(shape)
        self.G_o = np.asarray(stored.get("G_o", np.zeros(shape)), dtype=float).reshape(shape)
        self.Pr = float(stored.get("Pr", 0.0))
        self.ep = [float(x) for x in stored.get("ep", [])][-EP_WINDOW:]
        self.ep_cycles = [int(x) for x in stored.get("ep_cycles", [])][-EP_WINDOW:]
        self.last_cycle = int(stored.get("last_cycle", -1))
        self.folded = int(stored.get("folded", -1))
        chosen = stored.get("chosen")
        self.chosen = None if chosen is None else np.asarray(chosen, dtype=float).reshape(N_FEATURES)
        self.value = float(stored.get("value", 0.0))
        self.updates = int(stored.get("updates", 0))
