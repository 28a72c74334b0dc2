"""Reward accounting of the police learners (docs/model.md, Learning): an opened path is paid later.

A police that opens a path is not rewarded at once: the traffic the path lets through takes
time to come. The path is noted when opened and settled ``REWARD_HORIZON_CYCLES`` later (all
still pending at the end of the run), from the walkers each road logged. Mixed into
``engine.Simulation``.
"""

from __future__ import annotations

from rescue_des.world import CIVILIAN

REWARD_HORIZON_CYCLES = 20  # an opened path's reward counts the traffic of the next 20 cycles


class RewardAccounting:
    def note_path_cleared(self, police, path: int, requesters: set[int]) -> None:
        """A police opened a path; its reward is settled later, when the traffic it let through is known."""
        self.cleared_log.append((self.now, police.index, path, len(requesters)))
        police.pending_rewards.append((self.now, path, frozenset(requesters)))

    def settle_rewards(self, police, final: bool = False) -> None:
        """Give the police's learner the reward of every path it opened at least ``REWARD_HORIZON``
        cycles ago (the traffic an opened road lets through takes time to come); all at the end."""
        horizon = REWARD_HORIZON_CYCLES * self.dt
        due = [p for p in police.pending_rewards if final or p[0] + horizon <= self.now]
        police.pending_rewards = [p for p in police.pending_rewards if p not in due]
        for t_clear, path, requesters in due:
            reward, parts = self.path_reward(path, t_clear, requesters, police.h)
            police.emit_learning(police.learner.on_cleared(police, path, reward, parts))

    def path_reward(self, path: int, since: float, requesters: frozenset[int], opener: int) -> tuple[float, dict]:
        """Positive reward of an opened path (the PRL paper, §4.1; docs/model.md, Learning): the agents that had requested it, the
        agents that passed through it since it was opened, and half a point per civilian. The
        police that opened it (``opener``) is not its own traffic: walking back through its path
        on its way elsewhere is no one let through."""
        roads = self.prepared.paths.members(path)
        passed: set[int] = set()
        until = since + REWARD_HORIZON_CYCLES * self.dt
        for r in roads.tolist():
            passed.update(h for t, h in self.road_walkers.get(r, ()) if since <= t < until)
        passed.discard(opener)
        agents = {h for h in passed if self.humans.kind[h] != CIVILIAN}
        civilians = passed - agents
        parts = {
            "requesters": float(len(requesters)),
            "agents_passed": float(len(agents)),
            "civilians_passed": float(len(civilians)),
        }
        return parts["requesters"] + parts["agents_passed"] + 0.5 * parts["civilians_passed"], parts

    def finish_learning(self) -> None:
        """At the end of a run every pending reward is settled, so no opened path goes unpaid."""
        for police in self.police:
            if hasattr(police, "pending_rewards"):
                self.settle_rewards(police, final=True)
