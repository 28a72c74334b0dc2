"""Reward accounting of the police learners (docs/model.md, Learning): an opened path is paid later.

A police that opens a path is not rewarded at once: the traffic the path lets through takes
time to come. The path is noted when opened and settled ``REWARD_HORIZON_CYCLES`` later (all
still pending at the end of the run), from the walkers each road logged; the police gets a
``RewardContext`` and hands it to its learner. The unpaid paths are kept here, by police, not on
the agents. One part of ``engine.Simulation`` (``sim.rewards``; the police reach it through their
view, ``AgentView.rewards``).
"""

from __future__ import annotations

from dataclasses import dataclass

from rescue_des.city.paths import Paths
from rescue_des.police.learner import RewardContext
from rescue_des.world import CIVILIAN, World

REWARD_HORIZON_CYCLES = 20  # an opened path's reward counts the traffic of the next 20 cycles


@dataclass(frozen=True)
class PendingReward:
    """A path a police opened, its reward not settled yet."""

    opened: float  # simulated seconds
    path: int
    requesters: frozenset[int]


class RewardAccounting:
    def __init__(self, world: World, paths: Paths) -> None:
        self.world, self.paths, self.clock = world, paths, world.clock
        self.cleared_log: list[tuple[float, int, int, int]] = []  # (time, police, path, requesters)
        #: police index → the paths it opened whose reward is still to come, oldest first
        self.pending_rewards: dict[int, list[PendingReward]] = {}

    def note_path_cleared(self, police, path: int, requesters: set[int]) -> None:
        """A police opened a path; its reward is settled later, when the traffic it let through is known."""
        now = self.clock.now
        self.cleared_log.append((now, police.index, path, len(requesters)))
        self.pending_rewards.setdefault(police.index, []).append(PendingReward(now, path, frozenset(requesters)))

    def settle_rewards(self, police, final: bool = False) -> None:
        """Give the police the reward of every path it opened at least ``REWARD_HORIZON`` cycles ago
        (the traffic an opened road lets through takes time to come); all at the end."""
        pending = self.pending_rewards.get(police.index)
        if not pending:
            return
        dt, now = self.clock.dt, self.clock.now
        horizon = REWARD_HORIZON_CYCLES * dt
        due = [p for p in pending if final or p.opened + horizon <= now]
        if not due:
            return
        self.pending_rewards[police.index] = [p for p in pending if not (final or p.opened + horizon <= now)]
        for p in due:
            reward, parts = self.path_reward(p.path, p.opened, p.requesters, police.h)
            ctx = RewardContext(
                path=p.path,
                reward=reward,
                parts=parts,
                cycle=self.clock.cycle,
                opened_cycle=int(p.opened // dt),
                police=police.index,
            )
            police.rewarded(ctx)

    def path_reward(self, path: int, since: float, requesters: frozenset[int], opener: int) -> tuple[float, dict]:
        """Positive reward of an opened path (the PRL paper, §4.1; docs/model.md, Learning): the agents that had requested it, the
        agents that passed through it since it was opened, and half a point per civilian. The
        police that opened it (``opener``) is not its own traffic: walking back through its path
        on its way elsewhere is no one let through."""
        roads = self.paths.members(path)
        passed: set[int] = set()
        until = since + REWARD_HORIZON_CYCLES * self.clock.dt
        walkers, kind = self.world.road_walkers, self.world.humans.kind
        for r in roads.tolist():
            passed.update(h for t, h in walkers.get(r, ()) if since <= t < until)
        passed.discard(opener)
        agents = {h for h in passed if kind[h] != CIVILIAN}
        civilians = passed - agents
        parts = {
            "requesters": float(len(requesters)),
            "agents_passed": float(len(agents)),
            "civilians_passed": float(len(civilians)),
        }
        return parts["requesters"] + parts["agents_passed"] + 0.5 * parts["civilians_passed"], parts

    def finish_learning(self, police: list) -> None:
        """At the end of a run every pending reward is settled, so no opened path goes unpaid."""
        for p in police:
            self.settle_rewards(p, final=True)
