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

from rescue_des.arguments import as_scenario
from rescue_des.city.prepared import PreparedCity
from rescue_des.rl import episode as ep
from rescue_des.scenario import Scenario


class RescuePoliceEnv(gym.Env):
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
        ep.check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.scenario = as_scenario(scenario)
        self.cycles, self.limit = ep.check_common(self.scenario, cycles, reward, max_candidates, illegal_action, others)
        self.reward_mode = reward
        self.illegal_action = illegal_action
        self.others = others
        self.coefficients = coefficients
        self.recording = (ep.check_recording("rerun", rerun, ".rrd"), ep.check_recording("mcap", mcap, ".mcap"))
        self.prepared = prepared or ep.prepare(self.scenario)
        self.police = ep.check_police_index(police, len(self.prepared.police_partition))
        self._bounds = ep.position_bounds(self.prepared)
        self.observation_space = ep.observation_space(self.limit, self.cycles, self._bounds)
        self.action_space = spaces.Discrete(self.limit)
        self.episodes = 0
        self.episode: ep.Episode | None = None
        self._done = True

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        seed = ep.check_seed(seed)
        super().reset(seed=seed)
        run_seed = seed if seed is not None else int(self.np_random.integers(2**31 - 1))
        if self.episode is not None:
            self.episode.close(complete=False)
        self.episode = ep.Episode(
            self.scenario,
            self.prepared,
            run_seed,
            self.cycles,
            [self.police],
            self.others,
            self.limit,
            self._bounds,
            self.coefficients,
            ep.recording_paths(*self.recording, self.episodes, run_seed),
        )
        self.episodes += 1
        self.episode.advance()
        self.episode.take_rewards(self.reward_mode)
        self._done = False
        return self.episode.observation(self.police), self.episode.info(self.police)

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict]:
        episode = self.episode
        if episode is None or self._done:
            raise ep.EpisodeOver("the episode is over: call reset()" if episode else "call reset() before step()")
        row = ep.as_row(action, self.limit, f"police {self.police}")
        chosen = {}
        request = episode.pending.get(self.police)
        if request is not None:  # none only when the police had nothing to choose at reset
            n = len(request.options)
            illegal = row >= n
            if illegal and self.illegal_action == "raise":
                raise ep.ActionError(
                    f"the action of police {self.police} is row {row}, masked: it has {n} candidate(s), "
                    f"rows 0..{n - 1} (see action_mask)"
                )
            row %= n
            chosen = {
                "chosen_path": int(request.options.paths[row]),
                "chosen_value": float(request.options.values[row]),
                "illegal_action": bool(illegal),
            }
            episode.answer(self.police, row)
        episode.advance()
        prl, total, delta = episode.take_rewards(self.reward_mode)
        terminated = episode.over or not episode.alive(self.police)
        self._done = terminated
        info = episode.info(self.police) | {"reward_prl": float(prl[self.police]), "reward_score": float(delta)}
        return episode.observation(self.police), float(total[self.police]), bool(terminated), False, info | chosen

    def render(self) -> None:
        """Nothing to draw (``render_mode`` is None): record an episode with ``rerun=`` to watch it."""
        return None

    def action_masks(self) -> np.ndarray:
        """The rows that hold a candidate now (bool), for maskable learners."""
        if self.episode is None:
            return np.zeros(self.limit, bool)
        return self.episode.observation(self.police)["action_mask"].astype(bool)

    @property
    def result(self):
        """The finished run's ``RunResult``, None before the end."""
        return None if self.episode is None else self.episode.result

    def close(self) -> None:
        if self.episode is not None:
            self.episode.close(complete=self.episode.over)
