"""One police as a Gymnasium environment: ``RescuePoliceEnv`` (``gymnasium.make("rescue_des/Police-v0")``).

For single-agent libraries. The other police follow a fixed rule (``uniform``, ``expert``,
``belbic``, ``prl``) or a given policy callable; every other responder behaves as in ``run``.
A step is one decision of the controlled police; the simulation runs on to its next one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rescue_des.city.prepared import PreparedCity
from rescue_des.rl import episode as ep
from rescue_des.rl.env_core import EpisodeEnv
from rescue_des.scenario import Scenario


class RescuePoliceEnv(EpisodeEnv, gym.Env):
    """Police ``police`` of a scenario choosing the path to clear next; observation, action and
    rewards as one agent of ``RescueParallelEnv`` (see there).

    Gymnasium assumes that every action of the action space can be taken (``check_env`` steps with
    unmasked samples), so by default a masked row is taken modulo the number of candidates
    (``infos["illegal_action"]`` says so); ``illegal_action="raise"`` makes it an error, for
    learners that use the mask (``action_masks()`` returns it, as sb3-contrib's MaskablePPO expects).
    The episode terminates when the run ends or the police dies (the run is then finished first).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        scenario: Scenario | str | Path | None = None,
        *,
        police: int = 0,
        others: str | ep.Policy = "uniform",
        coefficients: dict | None = None,
        cycles: int | None = None,
        reward: ep.RewardMode = "prl",
        max_candidates: int = 32,
        illegal_action: ep.IllegalAction = "wrap",
        rerun: str | Path | None = None,
        mcap: str | Path | None = None,
        prepared: PreparedCity | None = None,
        render_mode: str | None = None,
    ) -> None:
        """Arguments as ``RescueParallelEnv``'s, but ``police``: the index of the one police that
        acts (an integer, numpy's too). ``render_mode``: None only (``metadata["render_modes"]``
        is empty; ``render()`` returns None): to watch an episode, record it with ``rerun=``."""
        self._configure(
            scenario=scenario,
            cycles=cycles,
            reward=reward,
            max_candidates=max_candidates,
            others=others,
            coefficients=coefficients,
            illegal_action=illegal_action,
            rerun=rerun,
            mcap=mcap,
            prepared=prepared,
            render_mode=render_mode,
        )
        self.police = ep.check_police_index(police, len(self.prepared.police_partition))
        self.observation_space = ep.observation_space(self.limit, self.cycles, self._bounds)
        self.action_space = spaces.Discrete(self.limit)
        self._done = True

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        seed = ep.check_seed(seed)
        super().reset(seed=seed)
        run_seed = seed if seed is not None else int(self.np_random.integers(2**31 - 1))
        self._start_episode([self.police], run_seed)
        self._done = False
        return self.episode.observation(self.police), self.episode.info(self.police)

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict]:
        episode = self.episode
        if episode is None or self._done:
            raise ep.EpisodeOver("the episode is over: call reset()" if episode else "call reset() before step()")
        who = f"police {self.police}"
        row = ep.as_row(action, self.limit, who)
        chosen = {}
        request = episode.pending.get(self.police)
        if request is not None:  # none only when the police had nothing to choose at reset
            row, chosen = self._chosen_row(request, row, who, "action_masks()")
            episode.answer(self.police, row)
        episode.advance()
        prl, total, delta = episode.take_rewards(self.reward_mode)
        terminated = episode.over or not episode.alive(self.police)
        self._done = terminated
        info = episode.info(self.police) | {"reward_prl": float(prl[self.police]), "reward_score": float(delta)}
        return episode.observation(self.police), float(total[self.police]), bool(terminated), False, info | chosen

    def action_masks(self) -> np.ndarray:
        """The rows that hold a candidate now (bool), for maskable learners."""
        if self.episode is None:
            return np.zeros(self.limit, bool)
        return self.episode.observation(self.police)["action_mask"].astype(bool)
