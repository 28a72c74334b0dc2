"""Reinforcement-learning environments over the simulator: the police as learners' agents.

- ``RescueParallelEnv``: a PettingZoo ``ParallelEnv``, the police ``police_0`` … as agents;
- ``RescuePoliceEnv``: a Gymnasium ``Env`` for one police (also ``gymnasium.make("rescue_des/Police-v0")``).

Needs the ``rl`` extra (``pip install 'rescue_des[rl]'``: gymnasium and pettingzoo); the rest of
the package never imports this one.
"""

from __future__ import annotations

try:
    import gymnasium
    import pettingzoo  # noqa: F401
except ImportError as exc:  # without the extra: say what to install
    raise ImportError(
        f"rescue_des.rl needs the 'rl' extra ({exc.name} is missing): pip install 'rescue_des[rl]'"
    ) from exc

from rescue_des.rl.episode import ActionError, EpisodeOver, UnknownAgent
from rescue_des.rl.parallel import RescueParallelEnv
from rescue_des.rl.single import RescuePoliceEnv

GYM_ID = "rescue_des/Police-v0"
if GYM_ID not in gymnasium.registry:
    gymnasium.register(id=GYM_ID, entry_point="rescue_des.rl.single:RescuePoliceEnv")

__all__ = ["GYM_ID", "ActionError", "EpisodeOver", "RescueParallelEnv", "RescuePoliceEnv", "UnknownAgent"]
