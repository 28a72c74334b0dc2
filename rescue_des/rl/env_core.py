"""What the PettingZoo and the Gymnasium environments share, so that each says only how it differs.

Both take the same settings, checked the same way; both start an episode alike (the run up to
its first decision, its first rewards taken); both read an action as a row of the masked
candidates, wrapped or refused; both record, report and close an episode alike. What differs is
the shape of a step: many agents' dicts against one agent's tuple.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from rescue_des.arguments import as_scenario
from rescue_des.city.prepared import PreparedCity
from rescue_des.rl import episode as ep
from rescue_des.scenario import Scenario


class EpisodeEnv:
    """A mixin for the environments: their settings, their episodes, and the action rule."""

    metadata: ClassVar[dict]
    episode: ep.Episode | None

    def _configure(
        self,
        *,
        scenario: Scenario | str | Path | None,
        cycles: int | None,
        reward: ep.RewardMode,
        max_candidates: int,
        others: str | ep.Policy,
        coefficients: dict | None,
        illegal_action: ep.IllegalAction,
        rerun: str | Path | None,
        mcap: str | Path | None,
        prepared: PreparedCity | None,
        render_mode: str | None,
    ) -> None:
        """Check and keep the settings both environments take (every bad one raises here, before
        a city is prepared)."""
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
        self._bounds = ep.position_bounds(self.prepared)
        self.episodes = 0
        self.episode = None

    def _start_episode(self, controlled: list[int], run_seed: int) -> ep.Episode:
        """A new episode (the previous one closed, unfinished): the run goes on to the first
        decision of a controlled police, and the rewards so far are taken, so the first step's
        rewards are its own."""
        if self.episode is not None:
            self.episode.close(complete=False)
        self.episode = ep.Episode(
            self.scenario,
            self.prepared,
            run_seed,
            self.cycles,
            controlled,
            self.others,
            self.limit,
            self._bounds,
            self.coefficients,
            ep.recording_paths(*self.recording, self.episodes, run_seed),
        )
        self.episodes += 1
        self.episode.advance()
        self.episode.take_rewards(self.reward_mode)
        return self.episode

    def _chosen_row(self, request: Any, row: int, who: str, mask_name: str) -> tuple[int, dict]:
        """The candidate an action's row (``ep.as_row``'s) takes, and what ``infos`` say of it: a
        row past the candidates wraps (``illegal_action="wrap"``) or raises ``ActionError``."""
        n = len(request.options)
        illegal = row >= n
        if illegal and self.illegal_action == "raise":
            raise ep.ActionError(
                f"the action of {who} is row {row}, masked: it has {n} candidate(s), rows 0..{n - 1} "
                f"(see {mask_name}; illegal_action='wrap' takes the row modulo the candidates)"
            )
        row %= n
        return row, {
            "chosen_path": int(request.options.paths[row]),
            "chosen_value": float(request.options.values[row]),
            "illegal_action": bool(illegal),
        }

    def render(self) -> None:
        """Nothing to draw (``render_mode`` is None): record an episode with ``rerun=`` to watch it."""
        return None

    @property
    def result(self):
        """The finished run's ``RunResult`` (what ``run`` returns), None before the end."""
        return None if self.episode is None else self.episode.result

    def close(self) -> None:
        if self.episode is not None:
            self.episode.close(complete=self.episode.over)
