"""Damage and health of people, one cycle at a time (SPEC §5).

Each human carries three damage rates ``d`` (collapse, bury, fire: the HP lost per cycle
to each cause) and an integer HP (10000 at start). One cycle of :func:`step_damage`:

* **Growth**, outside a refuge, of the *active* kinds: ``d ← d + k·d² + l + N(0.1, 0.01)``.
  Collapse is active once the person is injured (``d_collapse > 0``, set at the quake by
  :func:`rescue_des.hazards.collapse.initial_injury`) and stays active; bury is active while
  the person is buried; fire while they are inside a burning building. An inactive kind
  keeps its rate: an injury does not heal by itself outside a refuge.
* **In a refuge** no kind grows; every rate decays, ``d ← refuge_decay × d`` (0.5, so an
  injury fades within a few cycles), and a rate below ``heal_floor`` becomes 0.
* **HP** ``← max(0, HP − round(Σ d))`` in and out of refuges (a patient still loses the
  decaying remainder). HP never rises.
* Rates are capped at ``max_rate`` (10000: one cycle at it kills anyone).
* **Death** at HP 0 is final: a dead person's rates and HP no longer change.

Every call draws one normal per human and kind (3 n) from ``rng``, active or not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HP_START = 10000
COLLAPSE, BURY, FIRE = 0, 1, 2


@dataclass(frozen=True)
class InjuryParams:
    """The damage growth laws (SPEC §5, *RCRS* misc config)."""

    collapse_k: float = 2.5e-4  # quadratic growth of collapse damage
    collapse_l: float = 0.01  # linear growth of collapse damage
    bury_k: float = 3.5e-5
    bury_l: float = 0.01
    fire_k: float = 2.5e-4
    fire_l: float = 0.03
    noise_mean: float = 0.1  # mean of the normal term added to a growing rate
    noise_sd: float = 0.01  # its standard deviation
    refuge_decay: float = 0.5  # factor on every rate per cycle in a refuge
    heal_floor: float = 0.01  # a decaying rate below this becomes 0
    max_rate: float = float(HP_START)  # rates are capped here (one cycle at it kills anyone)


@dataclass(frozen=True)
class DamageState:
    """Damage rates and HP of every human, indexed by human."""

    collapse: np.ndarray  # float ≥ 0
    bury: np.ndarray  # float ≥ 0
    fire: np.ndarray  # float ≥ 0
    hp: np.ndarray  # int64, 0 … 10000

    @staticmethod
    def new(n: int, collapse: np.ndarray | None = None, hp: int = HP_START) -> DamageState:
        """``n`` healthy humans, with an optional initial collapse damage per human."""
        c = np.zeros(n) if collapse is None else np.asarray(collapse, dtype=float).copy()
        return DamageState(c, np.zeros(n), np.zeros(n), np.full(n, hp, dtype=np.int64))

    @property
    def alive(self) -> np.ndarray:
        return self.hp > 0

    @property
    def total(self) -> np.ndarray:
        """Σ d, the HP lost next cycle before growth."""
        return self.collapse + self.bury + self.fire


def _grow(d: np.ndarray, k: float, lin: float, noise: np.ndarray, cap: float) -> np.ndarray:
    return np.clip(d + k * d * d + lin + noise, 0.0, cap)


def step_damage(
    state: DamageState,
    in_refuge_mask: np.ndarray,
    in_burning_mask: np.ndarray,
    buried_mask: np.ndarray,
    rng: np.random.Generator,
    params: InjuryParams | None = None,
) -> DamageState:
    """One cycle of damage for every human (module docstring); returns a new state."""
    params = params or InjuryParams()
    n = len(state.hp)
    noise = rng.normal(params.noise_mean, params.noise_sd, size=(3, n))
    alive = state.hp > 0
    refuge = np.asarray(in_refuge_mask, dtype=bool)
    outside = alive & ~refuge
    healing = alive & refuge

    grow_c = outside & (state.collapse > 0)
    grow_b = outside & np.asarray(buried_mask, dtype=bool)
    grow_f = outside & np.asarray(in_burning_mask, dtype=bool)

    def update(d, active, k, lin, eps):
        grown = np.where(active, _grow(d, k, lin, eps, params.max_rate), d)
        decayed = d * params.refuge_decay
        decayed = np.where(decayed < params.heal_floor, 0.0, decayed)
        return np.where(healing, decayed, grown)

    collapse = update(state.collapse, grow_c, params.collapse_k, params.collapse_l, noise[COLLAPSE])
    bury = update(state.bury, grow_b, params.bury_k, params.bury_l, noise[BURY])
    fire = update(state.fire, grow_f, params.fire_k, params.fire_l, noise[FIRE])

    loss = np.rint(collapse + bury + fire).astype(np.int64)
    hp = np.where(alive, np.maximum(state.hp - loss, 0), state.hp)
    return DamageState(collapse=collapse, bury=bury, fire=fire, hp=hp.astype(np.int64))
