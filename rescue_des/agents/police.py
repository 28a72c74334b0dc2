"""Police forces: score the paths of their territory with V = Σ αᵢ c_ik, clear the best, repeat.

Candidates are the paths of the police's partition that its belief knows to be blocked; when
none is known, the paths whose state is unknown (it goes to look). Free police choose over
the whole map and put requested paths first. A police clears whatever blocks its own way
(it is never locked), clears every blocked road of its target at the scenario's rate from
the road's end, and chooses again after each path, or earlier when news makes the target
worthless (known open from end to end; the path counts as its own cleared path, with its
reward, when it opened some of it itself). Every choice is a ``Decision`` event.

The choice among the candidates is the scenario's policy (greedy or ε-greedy on V) unless a
``chooser`` is set on the police: an external policy (``rescue_des.rl``'s environments) that
picks the candidate index. It is a generator function, so that it may wait (yield SimPy events)
while a learner outside the simulation decides; one that never yields chooses at once.

The police's learner (``police.learner.Learner``) sees the police only through the contexts the
police builds for it: a ``DecisionContext`` per choice, a ``CycleContext`` when a police cycle
begins (its reports, its own score estimate, its target), and a ``RewardContext`` that the
reward accounting (``rewards``) hands over when it settles a path's reward.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from types import MappingProxyType
from typing import Any

import numpy as np

from rescue_des.agents.base import Agent
from rescue_des.agents.belief import Belief
from rescue_des.comms import Item
from rescue_des.events import CoefficientUpdate, Decision, RoadCleared
from rescue_des.police import features as feat
from rescue_des.police.learner import CycleContext, DecisionContext, RewardContext, Update
from rescue_des.police.policy import choose, values
from rescue_des.score import FIERYNESS_WEIGHT
from rescue_des.world import POLICE_FORCE

TOP_CANDIDATES = 5

#: ``chooser(police, candidates, features, values, reason)`` → (generator returning) the index of
#: the chosen candidate; ``features`` (K, 8) and ``values`` (K,) are the candidates' c_ik and V.
Chooser = Callable[["PoliceForce", np.ndarray, np.ndarray, np.ndarray, str], Generator[Any, Any, int]]


class PoliceForce(Agent):
    kind = POLICE_FORCE
    chooser: Chooser | None = None  # None: the scenario's policy chooses
    reacts_to_news = True

    def __init__(self, sim, human: int, index: int, partition: int, learner) -> None:
        super().__init__(sim, human, index)
        self.partition = partition
        self.learner = learner
        paths = sim.prepared.path_partition
        self.territory = np.flatnonzero(paths == partition) if partition >= 0 else np.arange(len(paths))
        self.target: int | None = None
        self.worthless = False
        self.cleared_paths = 0
        self.decisions = 0
        self.reports_by_cycle: dict[int, int] = {}  # cycle → blockades reported to this police
        self._reports = MappingProxyType(self.reports_by_cycle)  # what its learner may read of them
        self._target_roads: tuple[int | None, list[int]] = (None, [])  # the target's roads, as a list

    def own_score(self) -> float:
        """The police's estimate of the legacy score from its belief alone (BELBIC's "Score"):
        everyone not known dead counts as alive, and known burnt or burning buildings as lost."""
        sim, b = self.sim, self.belief
        humans = sim.humans.n
        alive = humans - len(b.dead)
        weight = np.where(b.fieryness < 0, 1.0, FIERYNESS_WEIGHT[np.maximum(b.fieryness, 0)])
        area = sim.city.building_total_area
        ratio = float((weight * area).sum() / max(area.sum(), 1e-9))
        return (alive + alive / max(humans, 1)) * ratio**0.5

    @property
    def free(self) -> bool:
        return self.partition < 0

    # ---- belief about paths -------------------------------------------------------------
    def path_state(self, belief: Belief) -> tuple[np.ndarray, np.ndarray]:
        """(known blocked, known open) per path, from the belief's road states."""
        paths = self.sim.prepared.paths
        p = belief.passable
        blocked = paths.any_over_roads(p == 0)
        unknown = paths.any_over_roads(p < 0)
        return blocked, ~blocked & ~unknown

    def decision_belief(self) -> Belief:
        """What the police decides on: its belief, or with ``[police] knowledge = "truth"`` the
        world's state (``true_belief``; its own belief, its routes and its reports stay as they
        are, so only the choice knows more)."""
        if self.sim.scenario.police.knowledge == "truth":
            return self.sim.true_belief(self.belief)
        return self.belief

    def candidates(self, belief: Belief) -> tuple[np.ndarray, str]:
        blocked, known_open = self.path_state(belief)
        if self.free:
            requested = np.unique(
                [self.sim.prepared.paths.road_path[r] for r, who in belief.requests.items() if who]
            ).astype(np.int64)
            requested = requested[blocked[requested]] if len(requested) else requested
            if len(requested):
                return requested, "requests"
        cand = self.territory[blocked[self.territory]]
        if len(cand):
            return cand, "known_blocked"
        cand = self.territory[~known_open[self.territory]]
        if len(cand):
            return cand, "unknown"
        everywhere = np.flatnonzero(blocked)
        return everywhere, "elsewhere"

    def decide(self) -> Generator[Any, Any, int | None]:
        """The path to clear next (None: no candidate); ``path = yield from police.decide()``."""
        sim = self.sim
        belief = self.decision_belief()
        cand, reason = self.candidates(belief)
        if len(cand) == 0:
            return None
        counts = sim.path_counts(belief)
        xy = sim.humans.xy_of(self.h, sim.now)
        c = feat.features(cand, xy, belief, sim.path_geometry, counts, sim.city.building_xy)
        alpha = self.learner.alpha.copy()
        v = values(c, alpha)
        if self.chooser is None:
            k = choose(v, self.rng, sim.scenario.police.policy, float(sim.live["police.epsilon"]))
        else:
            k = yield from self.chooser(self, cand, c, v, reason)
        order = np.argsort(-v, kind="stable")[:TOP_CANDIDATES]
        if k not in order:
            order = np.concatenate([[k], order[:-1]])
        for shared in (c, v, alpha, cand):
            shared.flags.writeable = False  # the learner reads them; the Decision below too
        ctx = DecisionContext(
            features=c[k],
            chosen=int(k),
            value=float(v[k]),
            cycle=sim.cycle,
            path=int(cand[k]),
            alpha=alpha,
            police=self.index,
            candidate_features=c,
            candidate_values=v,
            candidate_paths=cand,
        )
        self.emit_learning(self.learner.on_decision(ctx))
        self.decisions += 1
        sim.emit(
            Decision(
                sim.now,
                sim.cycle,
                agent=self.h,
                police_index=self.index,
                chosen_path=int(cand[k]),
                value=float(v[k]),
                alpha=tuple(float(a) for a in alpha),
                candidates=tuple(int(cand[i]) for i in order),
                features=tuple(tuple(round(float(x), 4) for x in c[i]) for i in order),
                values=tuple(round(float(v[i]), 4) for i in order),
                reason=reason,
            )
        )
        return int(cand[k])

    def on_heard(self, items) -> None:
        blockades = items.blockade_reports()
        if blockades:
            c = self.sim.cycle
            self.reports_by_cycle[c] = self.reports_by_cycle.get(c, 0) + blockades
        if self.target is None or self.worthless:
            return
        if self._target_roads[0] != self.target:
            self._target_roads = (self.target, self.sim.prepared.paths.members(self.target).tolist())
        p = self.belief.passable
        if all(p[r] == 1 for r in self._target_roads[1]):  # a few roads: scalars beat an array op
            self.worthless = True

    # ---- learning ---------------------------------------------------------------------------
    def learn_cycle(self) -> None:
        """A police cycle begins: its learner hears what the police knows of it now."""
        ctx = CycleContext(
            cycle=self.sim.cycle, target=self.target, reports=self._reports, police=self.index, estimate=self.own_score
        )
        self.emit_learning(self.learner.on_cycle(ctx))

    def rewarded(self, ctx: RewardContext) -> None:
        """The reward accounting settled the reward of a path this police opened."""
        self.emit_learning(self.learner.on_reward(ctx))

    # ---- acting ---------------------------------------------------------------------------
    def live(self) -> Generator:
        self.learn_cycle()
        self.sim.rewards.settle_rewards(self)
        path = yield from self.decide()
        if path is None:
            yield from self.explore(self.territory_nodes())
            return
        self.target, self.worthless = path, False
        yield from self.work_on(path)
        self.target = None

    def territory_nodes(self) -> np.ndarray:
        roads = self.sim.prepared.paths.roads
        mask = np.isin(self.sim.prepared.paths.road_path[roads], self.territory)
        r = roads[mask]
        return np.unique(np.concatenate([self.sim.city.road_head[r], self.sim.city.road_tail[r]]))

    def path_nodes(self, path: int) -> tuple[list[int], list[int]]:
        """Roads of the path in chain order and the node sequence they join."""
        city = self.sim.city
        roads = [int(r) for r in self.sim.prepared.paths.members(path)]
        h, t = int(city.road_head[roads[0]]), int(city.road_tail[roads[0]])
        if len(roads) > 1:
            nh, nt = int(city.road_head[roads[1]]), int(city.road_tail[roads[1]])
            start = t if h in (nh, nt) else h
        else:
            start = h
        nodes = [start]
        for r in roads:
            a, b = int(city.road_head[r]), int(city.road_tail[r])
            nodes.append(b if nodes[-1] == a else a)
        return roads, nodes

    def work_on(self, path: int) -> Generator:
        sim = self.sim
        roads, nodes = self.path_nodes(path)
        xy = sim.city.node_xy[self.node]
        if np.linalg.norm(sim.city.node_xy[nodes[-1]] - xy) < np.linalg.norm(sim.city.node_xy[nodes[0]] - xy):
            roads, nodes = roads[::-1], nodes[::-1]
        result = yield from self.travel_clearing(nodes[0])
        if result != "arrived":
            return
        requesters = set()
        for r in roads:
            requesters |= self.belief.requests.get(r, set())
        opened = 0  # roads of the path this police opened itself
        for r in roads:
            if not self.alive:
                return
            if self.worthless:  # news: the path is open. Its own work counts; others' does not
                if opened:
                    break
                return
            # from where it stands it clears every road of the path within clearing distance
            roads_now = sim.world.roads
            for near in self.within_reach(roads):
                if roads_now.cost[near] > 0:
                    yield from self.clear_road(near)
                    opened += int(roads_now.cost[near] <= 0)
            if roads_now.cost[r] > 0:
                yield from self.clear_road(r)
                opened += int(roads_now.cost[r] <= 0)
            yield from self.walk_road(r)
            self.perceive()
            self.flush()
        if not opened:  # open already, or opened by others: nothing of it is this police's work
            return
        self.cleared_paths += 1
        sim.rewards.note_path_cleared(self, path, requesters)

    def within_reach(self, roads: list[int]) -> list[int]:
        """The roads (of ``roads``) whose nearest point is within ``police.clear_distance`` of the
        police's node: the roads it stands on always, short or parallel neighbours too."""
        city = self.sim.city
        p = city.node_xy[self.node]
        reach = float(self.sim.live["police.clear_distance"])
        out = []
        for r in roads:
            a, b = city.node_xy[city.road_head[r]], city.node_xy[city.road_tail[r]]
            ab = b - a
            t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
            if float(np.linalg.norm(a + t * ab - p)) <= reach:
                out.append(r)
        return out

    def travel_clearing(self, target: int) -> Generator:
        """Police are never locked: they take the shortest road anyway and clear what blocks it."""
        return (yield from self.travel(target, keep_going=lambda: not self.worthless))

    def route_when_locked(self, target: int) -> list[int] | None:
        return self.sim.ideal_route(self.node, target)

    def meet_blockade(self, road: int) -> Generator:
        yield from self.clear_road(road)
        return True

    def clear_road(self, road: int) -> Generator:
        sim, roads = self.sim, self.sim.world.roads
        while self.alive and roads.cost[road] > 0:
            done = sim.world.clear_road(road, float(sim.live["police.clear_rate"]))
            sim.emit(RoadCleared(sim.now, sim.cycle, self.h, road, done, float(roads.cost[road])))
            yield self.next_cycle()
            self.learn_cycle()
        if roads.cost[road] > 0:  # it died before the road was open: nothing to announce
            return
        self.belief.learn_road(road, True, sim.now)
        self.belief.drop_requests([road])
        self.tell(Item("cleared", road, 1.0, seen=sim.now))
        self.flush()

    def emit_learning(self, update: Update | None) -> None:
        if not update:
            return
        sim = self.sim
        sim.emit(
            CoefficientUpdate(
                sim.now,
                sim.cycle,
                agent=self.h,
                police_index=self.index,
                method=self.learner.method,
                alpha_before=tuple(float(a) for a in update["alpha_before"]),
                alpha_after=tuple(float(a) for a in update["alpha_after"]),
                signals={k: float(v) for k, v in update.get("signals", {}).items()},
            )
        )
