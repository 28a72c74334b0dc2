"""What every agent does: look, remember, tell, and walk the road graph on its own belief.

An agent is one SimPy process. A move along a road is a timeout of ``length / speed``; the
agent looks around from every node it reaches. A road it finds impassable goes into its
belief and it plans again; when no route is left in its belief it is *locked*: it sends a
clear request for the first blocked road on its ideal route and waits a cycle. Subclasses
implement ``live()``, the agent's own loop.
"""

from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np

from rescue_des.agents.world_api import AgentView
from rescue_des.comms import Item, Packet
from rescue_des.events import AgentAction
from rescue_des.hazards.fire import REPORTED_FIERYNESS
from rescue_des.world import KIND_NAMES


def hear_all(agents: list[Agent], packet: Packet, t: float) -> None:
    """Deliver one message to all its receivers: the road and fire arrays of every receiver's
    belief in one pass over their shared store, then each receiver's few other items. The
    same as ``hear`` one receiver after the other, since a receiver's hearing touches only
    its own state."""
    beliefs = [a.belief for a in agents]
    store = beliefs[0].store if beliefs else None
    if store is None or any(b.store is not store for b in beliefs):
        for a in agents:
            a.hear(packet, t)
        return
    topics = packet.topics()
    if "blockade" in topics or "cleared" in topics:
        store.hear_roads(beliefs, *packet.road_states())
    if "fire" in topics:
        store.hear_fires(beliefs, *packet.fires())
    if "cleared" in topics or packet.others():
        for a in agents:
            a.hear_rest(packet)
    else:  # nothing else to fold in: only the agents that react to news hear more
        for a in agents:
            if a.reacts_to_news:
                a.on_heard(packet)


class Agent:
    kind: int = -1
    speed_key = "agent_m_per_min"  # this kind's speed in the scenario's [movement] (RCRS traffic3: 0.7 m/s)
    uses_radio: bool = True
    reacts_to_news = False  # True where ``on_heard`` does something (police)
    resting = None  # a civilian asleep in a refuge (``Civilian.rest``) neither acts nor hears

    def __init__(self, sim: AgentView, human: int, index: int) -> None:
        self.sim = sim
        self.h = int(human)
        self.index = index  # position among agents of its kind
        self.speed = getattr(sim.scenario.movement, self.speed_key) / 60.0  # m/s
        self.belief = sim.belief_for(self.h)
        self.outbox: list[Item] = []
        self.locked_road: int | None = None
        self._last_flush = -1
        self._last_look = -1
        self._plan_key: tuple | None = None
        self._plan_matrix = None
        self._matrix_version = -1
        self._route: list[int] | None = None
        self._route_from = -1
        self._first_blocked: tuple[tuple[int, int, int], int | None] | None = None
        self._oldest_block: tuple[int, float] = (-1, -np.inf)  # (belief version, oldest sighting of a known blockade)
        self.rng = sim.agent_rng(self.h)

    # ---- identity and state ---------------------------------------------------------------
    @property
    def label(self) -> str:
        return f"{KIND_NAMES[self.kind]}#{self.index}"

    @property
    def node(self) -> int:
        return int(self.sim.humans.node[self.h])

    @property
    def alive(self) -> bool:
        return bool(self.sim.alive[self.h])

    def act(self, action: str, target: int = -1, detail: str = "") -> None:
        self.sim.emit(AgentAction(self.sim.now, self.sim.cycle, self.h, action, int(target), detail))

    # ---- perception -----------------------------------------------------------------------
    def perceive(self, force: bool = False) -> None:
        """Look around from the current node: once per cycle, as RCRS agents get one sense a cycle
        (``force`` for a second look, e.g. at the fire being fought)."""
        sim, b, t = self.sim, self.belief, self.sim.now
        if sim.cycle == self._last_look and not force:
            return
        self._last_look = sim.cycle
        world = sim.world
        node = self.node
        roads = sim.sight.roads(node)
        if len(roads):
            passable = world.passable_now()[roads]
            for r in b.learn_roads(roads, passable, t):
                ok = bool(b.passable[r])
                self.outbox.append(Item("cleared" if ok else "blockade", int(r), float(ok), seen=t))
                if ok:
                    b.drop_requests([r])
        far = sim.far_fires_seen_from(node)
        if len(far):  # from afar only fires show (their fieryness); the rest is seen up close, below
            self._learn_fires(far, world.fire_state.fieryness[far], t)
        buildings = sim.sight.buildings(node)
        if len(buildings):
            self._learn_fires(buildings, world.fire_state.fieryness[buildings], t)
            for person in world.humans_in(buildings):
                if not sim.alive[person]:
                    if person not in b.dead:
                        b.learn_dead(int(person))
                        self.outbox.append(Item("dead", int(person), 0.0, seen=t))
                    continue
                buried = float(sim.humans.buried[person])
                hurt = world.waits_for_ambulance(person)
                building = int(sim.humans.building[person])
                if b.learn_buried(int(person), building, buried, t, hurt=hurt):
                    topic = "injured" if hurt and buried <= 0 else "buried"
                    self.outbox.append(Item(topic, int(person), buried, building, seen=t))

    def _learn_fires(self, buildings: np.ndarray, fieryness: np.ndarray, t: float) -> None:
        b = self.belief
        changed = b.learn_fires(buildings, fieryness, t)
        if len(changed):
            for k, f in zip(changed.tolist(), b.fieryness[changed].tolist(), strict=True):
                if f in REPORTED_FIERYNESS:
                    self.outbox.append(Item("fire", k, float(f), seen=t))

    def hear(self, items, t: float) -> None:
        """A message arrived: fold its items into the belief (newer knowledge wins)."""
        b = self.belief
        packet = items if isinstance(items, Packet) else Packet(items)
        roads, ok, seen = packet.road_states()
        if len(roads):
            b.learn_roads_at(roads, ok, seen)
        buildings, fieryness, fire_seen = packet.fires()
        if len(buildings) and b.fire_row >= 0:
            b.learn_fires(buildings, fieryness, fire_seen)
        self.hear_rest(packet)

    def hear_rest(self, packet: Packet) -> None:
        """What ``hear`` does after the road and fire arrays (which ``hear_all`` does for many
        receivers at once): requests, locked agents, victims, the dead; then ``on_heard``."""
        b = self.belief
        cleared = packet.cleared()
        if cleared:
            b.drop_requests(cleared)
        for it in packet.others():
            topic = it.topic
            if topic in ("buried", "injured"):
                if it.subject not in b.dead:
                    b.learn_buried(it.subject, it.extra, it.value, it.seen, hurt=topic == "injured")
            elif topic == "dead":
                b.learn_dead(it.subject)
            elif topic == "rescuing":
                b.rescuing[int(it.extra)] = (it.subject, it.seen)
            elif topic in ("clear_request", "locked"):
                b.note_locked(int(it.extra), it.subject, int(it.value), it.seen)
                b.learn_road(it.subject, False, it.seen)
            elif topic == "unlocked":
                b.unlock(int(it.extra))
        self.on_heard(packet)

    def on_heard(self, items: Packet) -> None:
        """Hook for agents that react to news (police re-deciding)."""

    def tell(self, item: Item) -> None:
        self.outbox.append(item)

    def flush(self, force: bool = False) -> None:
        """Send what is new, once per cycle: radio when it is up (an agent's share of the radio
        budget a cycle; what is left over goes at its next flush), voice otherwise."""
        cycle = self.sim.cycle
        if not self.outbox or (cycle == self._last_flush and not force):
            return
        self._last_flush = cycle
        items, self.outbox = self.outbox, []
        comms = self.sim.comms
        if self.uses_radio and comms.up["radio"]:
            budget_items = max(1, (comms.budget // 8) // max(1, self.sim.n_agents))
            sent = comms.radio(self.h, items[:budget_items])
            if not sent:
                comms.voice(self.h, items)
            elif len(items) > budget_items:  # its share of the budget is spent: the rest waits a cycle
                self.outbox = items[budget_items:]
        else:
            comms.voice(self.h, items, topic="help" if not self.uses_radio else "report")

    # ---- time -----------------------------------------------------------------------------
    def next_cycle(self):
        """Wait until one second after the next cycle's physics."""
        return self.sim.env.timeout(self.sim.until_next_cycle())

    # ---- movement -------------------------------------------------------------------------
    def plan(self, target: int) -> list[int] | None:
        """The rest of the route to ``target`` on the belief; recomputed only when the belief's
        blocked set changed, the target changed, or the agent left its planned route."""
        b = self.belief
        if self._plan_key is not None and self._plan_key[1] == target and self._route_from == self.node:
            planned_at = self._plan_key[0]
            if planned_at == b.version:
                return self._route  # None too: unreachable until the belief changes
            # only new blockades since: a route that avoids them all is still the shortest,
            # and an unreachable target stays unreachable
            unhurt = self._route is None or not b.blocked_mask()[self._route].any()
            if b.last_opening <= planned_at and unhurt:
                self._plan_key = (b.version, target)
                return self._route
        self._plan_key = (b.version, target)
        self._route = self.sim.route_trees.route(self.node, target, b.blocked_key(), b.blocked_mask(), self._matrix)
        self._route_from = self.node
        return self._route

    def _matrix(self):
        """The routing graph of the belief's blocked set, rebuilt (in place) after it changed."""
        b = self.belief
        if self._matrix_version != b.version:
            self._matrix_version = b.version
            self._plan_matrix = self.sim.prepared.graph.masked(b.blocked_mask(), out=self._plan_matrix)
        return self._plan_matrix

    def _advance_route(self, road: int) -> None:
        """After walking ``road``, the cached route continues from the new node."""
        if self._route and self._route[0] == road:
            self._route = self._route[1:]
            self._route_from = self.node

    def first_blocked_on_ideal_route(self, target: int) -> int | None:
        """The first road of the ideal route the belief knows blocked (asked again each cycle by
        a locked agent: kept while the node, the target and the blocked set stay the same)."""
        question = (self.node, target, self.belief.version)
        if self._first_blocked is not None and self._first_blocked[0] == question:
            return self._first_blocked[1]
        road = None
        ideal = self.sim.ideal_route(self.node, target)
        if ideal:
            blocked = self.belief.blocked_mask()
            road = next((int(r) for r in ideal if blocked[r]), None)
        self._first_blocked = (question, road)
        return road

    def walk_road(self, road: int) -> Generator:
        sim = self.sim
        head, tail = int(sim.city.road_head[road]), int(sim.city.road_tail[road])
        nxt = tail if self.node == head else head
        duration = float(sim.city.road_length[road]) / self.speed
        sim.world.set_off(self.h, road, nxt, duration)  # the person on board, if any, comes along
        yield sim.env.timeout(duration)
        sim.world.arrive(self.h, nxt)
        self._advance_route(road)

    def travel(self, target: int, keep_going: Callable[[], bool] | None = None) -> Generator:
        """Walk to ``target``; the generator's value is "arrived", "locked", "aborted" or "dead"."""
        sim = self.sim
        while self.node != target:
            if not self.alive:
                return "dead"
            self.perceive()
            route = self.plan(target) or self.route_when_locked(target)
            if route is None:
                return "locked"
            road = route[0]
            if not sim.world.passable_now()[road]:
                opened = yield from self.meet_blockade(road)
                if not opened:
                    continue
            if self.locked_road is not None:
                self.unlock()
            self.flush()  # what it has to say (unlocked, a blockade met) goes before it walks off
            yield from self.walk_road(road)
            self.perceive()
            self.flush()
            if keep_going is not None and not keep_going():
                return "aborted"
        return "arrived"

    def route_when_locked(self, target: int) -> list[int] | None:
        """No route on the belief: most agents are locked (None); police take the road anyway."""
        return None

    def meet_blockade(self, road: int) -> Generator:
        """The next road is impassable. The agent stands at its end, so it sees it: the belief
        learns it and the next plan avoids it. Returns whether the road is open now."""
        self.belief.learn_road(road, False, self.sim.now)
        self.outbox.append(Item("blockade", road, 0.0, seen=self.sim.now))
        return False
        yield

    def be_locked(self, target: int) -> Generator:
        """No route in the belief: ask the police for the first blocked road of the ideal route."""
        road = self.first_blocked_on_ideal_route(target)
        if road is not None and road != self.locked_road:
            if self.locked_road is not None:  # locked behind another road now: the old request goes
                self.belief.withdraw_request(self.locked_road, self.h)
            self.locked_road = road
            self.belief.add_request(road, self.h)
            self.tell(Item("clear_request", road, float(self.kind), self.h, seen=self.sim.now))
            self.act("locked", road)
        self.flush()
        yield self.next_cycle()
        self.forget_old_blocks()

    def unlock(self) -> None:
        self.locked_road = None
        self.tell(Item("unlocked", -1, float(self.kind), self.h, seen=self.sim.now))

    def forget_old_blocks(self, horizon_cycles: float = 20.0) -> None:
        """Blockades known only from long ago are doubted again, so a locked agent retries.

        Asked every cycle by a locked agent; while its blocked set stays the same, none can
        grow old before the oldest sighting among them does (a newer sighting only delays it),
        so the arrays are read again only then."""
        b = self.belief
        cutoff = self.sim.now - horizon_cycles * self.sim.dt
        version, oldest = self._oldest_block
        if version == b.version and oldest >= cutoff:
            return
        known = b.blocked_roads()
        seen = b.road_seen[known]
        old = known[seen < cutoff]
        if len(old):
            b.passable[old] = -1.0
            b.version += 1
            b.last_opening = b.version  # doubted roads may be open: routes are planned anew
            seen = b.road_seen[b.blocked_roads()]
        self._oldest_block = (b.version, float(seen.min()) if len(seen) else np.inf)

    def idle(self) -> Generator:
        self.flush()
        yield self.next_cycle()

    def explore(self, area_nodes: np.ndarray | None = None) -> Generator:
        """Nothing to do: walk toward a random node to discover fires, victims and blockades."""
        nodes = area_nodes if area_nodes is not None and len(area_nodes) else np.arange(self.sim.city.n_nodes)
        target = int(self.rng.choice(nodes))
        result = yield from self.travel(target, keep_going=lambda: not self.has_work())
        if result == "locked":
            yield from self.idle()

    def has_work(self) -> bool:
        return False

    # ---- the process ----------------------------------------------------------------------
    def run(self) -> Generator:
        yield self.sim.env.timeout(self.sim.agents_start_time())
        while self.alive:
            self.perceive()
            before = self.sim.now
            yield from self.live()
            if self.sim.now == before:  # a turn that took no time (nothing to do, aborted): wait a cycle
                yield from self.idle()
        if self.h in self.sim.world.carrying:  # a team that dies sets its passenger down where it is
            self.sim.world.unload(self.h, None)
        self.flush(force=True)

    def live(self) -> Generator:  # pragma: no cover - every kind overrides it
        raise NotImplementedError
        yield
