"""Damage and health of people, one cycle at a time (docs/model.md, Injuries and health; *RCRS* misc simulator).

Each human carries three damage rates ``d`` (collapse, bury, fire: the HP lost per cycle
to each cause) and an integer HP (10000 at start). Injuries *add* to a rate: a collapse and
a burial at the quake (:mod:`rescue_des.hazards.collapse`), and every cycle spent inside a
burning building a fire injury (passed in as ``fire_added``). One cycle of :func:`step_damage`:

* **Growth**, outside a refuge, of every rate above 0: ``d ← d + k·d² + l + N(0.1, 0.01)``
  (*RCRS* ``DamageType.progress``: a rate of 0 stays 0, so an unhurt person never starts to
  lose HP, and an injury keeps growing after the person is dug out, loaded or carried).
* **In a refuge** every rate is cleared to 0 and HP no longer falls (*RCRS* misc: "treat
  damage if in a refuge"; the legacy simulator of the papers' era did the same).
* **HP** ``← max(0, HP − round(Σ d))`` outside refuges. HP never rises.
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
    """The damage growth laws (*RCRS* misc config: docs/model.md, Injuries and health)."""

    collapse_k: float = 2.5e-4  # quadratic growth of collapse damage
    collapse_l: float = 0.01  # linear growth of collapse damage
    bury_k: float = 3.5e-5
    bury_l: float = 0.01
    fire_k: float = 2.5e-4
    fire_l: float = 0.03
    noise_mean: float = 0.1  # mean of the normal term added to a growing rate
    noise_sd: float = 0.01  # its standard deviation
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
        """Σ d, the damage rates now (``step_damage`` grows them first, then takes the HP)."""
        return self.collapse + self.bury + self.fire


def _grow(d: np.ndarray, k: float, lin: float, noise: np.ndarray, cap: float) -> np.ndarray:
    return np.clip(d + k * d * d + lin + noise, 0.0, cap)


def step_damage(
    state: DamageState,
    in_refuge_mask: np.ndarray,
    fire_added: np.ndarray | None,
    rng: np.random.Generator,
    params: InjuryParams | None = None,
) -> DamageState:
    """One cycle of damage for every human (module docstring); returns a new state.

    ``fire_added`` is the fire injury of this cycle per human (0 outside burning buildings)."""
    params = params or InjuryParams()
    n = len(state.hp)
    noise = rng.normal(params.noise_mean, params.noise_sd, size=(3, n))
    alive = state.hp > 0
    refuge = np.asarray(in_refuge_mask, dtype=bool)
    outside = alive & ~refuge
    fire0 = state.fire + (np.zeros(n) if fire_added is None else np.where(alive, fire_added, 0.0))

    def update(d, k, lin, eps):
        grown = np.where(outside & (d > 0), _grow(d, k, lin, eps, params.max_rate), d)
        return np.where(alive & refuge, 0.0, grown)

    collapse = update(state.collapse, params.collapse_k, params.collapse_l, noise[COLLAPSE])
    bury = update(state.bury, params.bury_k, params.bury_l, noise[BURY])
    fire = update(fire0, params.fire_k, params.fire_l, noise[FIRE])

    loss = np.rint(collapse + bury + fire).astype(np.int64)
    hp = np.where(outside, np.maximum(state.hp - loss, 0), state.hp)
    return DamageState(collapse=collapse, bury=bury, fire=fire, hp=hp.astype(np.int64))
