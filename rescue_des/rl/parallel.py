"""The police as PettingZoo agents: ``RescueParallelEnv``.

A step is one police decision. Police choose one at a time, in the order the simulation reaches
their decisions (those deciding at the same simulated instant come in successive steps with the
same cycle): choosing together would reorder what happens at that instant, and an episode would
no longer be the run it stands for. Every live police is in every step's dicts, as PettingZoo's
own turn-based games are in parallel form (``parallel_api_test`` asks it): the one that must
choose has ``infos[agent]["acting"] = True`` and a non-empty ``action_mask``; the others have an
empty mask and zero features, and their actions are ignored (they may be left out).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from rescue_des.city.prepared import PreparedCity
from rescue_des.rl import episode as ep
from rescue_des.rl.env_core import EpisodeEnv
from rescue_des.scenario import Scenario


class RescueParallelEnv(EpisodeEnv, ParallelEnv):
    """The police of a scenario as PettingZoo agents ``police_0`` … choosing the path to clear next.

    Observation per police (``Dict``): ``features`` (K, 8) the eight characteristics c_ik of up to
    K candidate paths, best under α = 1 first (row 0 is what ``run --police uniform`` chooses);
    ``action_mask`` (K,) int8, 1 for a row that holds a candidate; ``position`` (2,) where the
    police is, metres; ``cycle`` (1,). Action: a row (``Discrete(K)``), masked.

    Rewards (``reward=``): ``"prl"`` the PRL reward of each path the police opened (docs/model.md, Learning:
    requesters + other agents that passed + ½ per civilian in the 20 cycles after), in the step in
    which the engine settles it, as the learners get it; ``"score"`` the change of the legacy
    score over the step (the same for every police: summed over a police's steps, the change
    since it last chose); ``"both"`` their sum. ``infos`` carry both parts, the score, and for the
    police that chose: the chosen path and its value under α = 1.

    An agent is terminated when its police dies (in the next step) or when the run ends (the cycle
    is in the observation: the horizon is part of the task); nothing is truncated.
    ``reset(seed=s)`` runs the scenario with seed s, so the same seed and the same actions give
    the same episode; ``reset()`` draws the next seed from the generator of the last seeded reset.
    """

    metadata: ClassVar[dict] = {"name": "rescue_des_police_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(
        self,
        scenario: Scenario | str | Path | None = None,
        *,
        cycles: int | None = None,
        reward: ep.RewardMode = "prl",
        max_candidates: int = 32,
        police: Sequence[int] | None = None,
        others: str | ep.Policy = "uniform",
        coefficients: dict | None = None,
        illegal_action: ep.IllegalAction = "raise",
        rerun: str | Path | None = None,
        mcap: str | Path | None = None,
        prepared: PreparedCity | None = None,
        render_mode: str | None = None,
    ) -> None:
        """``police``: the police indices that are agents (a sequence of distinct integers, numpy's
        too; all by default); the rest follow ``others`` (``uniform``, ``expert``, ``belbic``,
        ``prl``, from ``coefficients`` if given, or a policy callable on their observation).
        ``max_candidates``: the rows K of an observation, 1..10000 (a decision has at most a few
        hundred candidates; rows past K are cut, the worst under α = 1 first).
        ``illegal_action="wrap"`` takes a masked row modulo the number of candidates instead of
        raising. ``rerun``/``mcap``: record every episode (every decision is a ``Decision``) to a
        ``.rrd``/``.mcap`` path in which ``{episode}`` and ``{seed}`` are filled in (a format spec
        such as ``{episode:03d}`` is allowed; ``{{``/``}}`` are literal braces); checked here.
        ``render_mode``: None only (``metadata["render_modes"]`` is empty; ``render()`` returns
        None): to watch an episode, record it."""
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
        n_police = len(self.prepared.police_partition)
        if n_police == 0:
            raise ValueError(f"scenario {self.scenario.name!r} has no police forces: there is no agent")
        self.controlled = ep.check_police_list(police, n_police)
        self.possible_agents = [f"police_{i}" for i in self.controlled]
        self._index = {name: i for name, i in zip(self.possible_agents, self.controlled, strict=True)}
        self.agents: list[str] = []
        self._obs = {a: ep.observation_space(self.limit, self.cycles, self._bounds) for a in self.possible_agents}
        self._action = {a: spaces.Discrete(self.limit) for a in self.possible_agents}
        self.np_random, _ = seeding.np_random(None)
        self._seeded = False

    def observation_space(self, agent: str) -> spaces.Dict:
        """The same object for an agent every call (PettingZoo asks it); one per agent.
        ``UnknownAgent`` (a ``KeyError``) for an agent not in ``possible_agents``."""
        return self._space(self._obs, agent)

    def action_space(self, agent: str) -> spaces.Discrete:
        """``Discrete(max_candidates)``, the same object every call; ``UnknownAgent`` as above."""
        return self._space(self._action, agent)

    def _space(self, spaces_of: dict, agent: Any):
        try:
            return spaces_of[agent]
        except (KeyError, TypeError):  # TypeError: an unhashable agent
            raise ep.UnknownAgent(
                f"no such agent {agent!r}; the agents are {', '.join(self.possible_agents)}"
            ) from None

    # ---- the episode -----------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        seed = ep.check_seed(seed)
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
            run_seed = seed
        else:
            run_seed = int(self.np_random.integers(2**31 - 1))
        self._start_episode(self.controlled, run_seed)
        self.agents = [a for a in self.possible_agents if self.episode.alive(self._index[a])]
        return (
            {a: self.episode.observation(self._index[a]) for a in self.agents},
            {a: self.episode.info(self._index[a]) for a in self.agents},
        )

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        episode = self.episode
        if episode is None:
            raise ep.EpisodeOver("call reset() before step()")
        if not self.agents:
            raise ep.EpisodeOver("the episode is over: call reset()")
        unknown = sorted(set(actions) - set(self.possible_agents))
        if unknown:
            raise ep.ActionError(f"no such agent {unknown[0]!r}; the agents are {', '.join(self.possible_agents)}")
        chosen: dict[str, dict] = {}
        answers = []
        for agent in self.agents:
            index = self._index[agent]
            request = episode.pending.get(index)
            if request is None:
                continue  # not choosing in this step: its action is ignored
            if agent not in actions:
                raise ep.ActionError(f"{agent} must choose a path in this step (infos[{agent!r}]['acting']); no action")
            row = ep.as_row(actions[agent], self.limit, agent)
            row, chosen[agent] = self._chosen_row(request, row, agent, "its action_mask")
            answers.append((index, row))
        for index, row in answers:  # every action is checked before the simulation moves on
            episode.answer(index, row)
        episode.advance()
        prl, total, delta = episode.take_rewards(self.reward_mode)
        live = self.agents
        observations, rewards, terminations, truncations, infos = {}, {}, {}, {}, {}
        for agent in live:
            index = self._index[agent]
            observations[agent] = episode.observation(index)
            rewards[agent] = float(total[index])
            terminations[agent] = episode.over or not episode.alive(index)
            truncations[agent] = False
            infos[agent] = episode.info(index) | {"reward_prl": float(prl[index]), "reward_score": float(delta)}
            infos[agent] |= chosen.get(agent, {})
        self.agents = [a for a in live if not terminations[a]]
        return observations, rewards, terminations, truncations, infos
