"""The agent layer's shortcuts give the answers of the plain computations they replace.

Each shortcut (shared shortest-path trees, a k-d tree for who hears a shout, one batched pass
for a message's receivers) is run side by side with the straightforward code on the same
inputs, and the outputs must be equal, not merely close: runs stay reproducible event by event.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import simpy

from rescue_des import engine
from rescue_des.agents.base import hear_all
from rescue_des.agents.belief import Belief, BeliefStore
from rescue_des.agents.perception import FarFires, far_fires
from rescue_des.city.generate import CityParams, generate_city
from rescue_des.city.routing import RouteTrees, road_graph
from rescue_des.comms import Comms, Item, Packet, in_earshot
from rescue_des.engine import Simulation, fire_params_for
from rescue_des.scenario import Scenario
from rescue_des.world import Humans


def test_shared_trees_give_the_routes_of_a_fresh_dijkstra() -> None:
    city = generate_city(CityParams(buildings=300), seed=3)
    graph = road_graph(city)
    trees = RouteTrees(graph, max_bytes=1)  # tiny: trees are dropped and rebuilt as well
    rng = np.random.default_rng(0)
    blocked_sets = [np.zeros(city.n_roads, bool)] + [rng.random(city.n_roads) < p for p in (0.05, 0.2, 0.4)]
    for _ in range(400):
        blocked = blocked_sets[int(rng.integers(len(blocked_sets)))]
        source, target = (int(x) for x in rng.integers(city.n_nodes, size=2))
        key = np.flatnonzero(blocked).tobytes()
        got = trees.route(source, target, key, blocked, lambda b=blocked: graph.masked(b))
        assert got == graph.route(source, target, blocked, matrix=graph.masked(blocked))
    assert trees.hits > 0 and trees.misses > 0


def test_bounded_searches_give_the_route_of_a_search_of_the_whole_map() -> None:
    """A grid of equal roads has many shortest routes of the same length: searches stopped early
    (tiny bounds, widened again and again), searches that end in a closed pocket, and a search
    of the whole map must still pick the same one, or bounded routing would change runs."""
    xs, ys = np.meshgrid(np.arange(12) * 50.0, np.arange(12) * 50.0)
    xy = np.column_stack([xs.ravel(), ys.ravel()])
    head = [k for k in range(144) if k % 12 < 11] + list(range(132))
    tail = [k + 1 for k in range(144) if k % 12 < 11] + [k + 12 for k in range(132)]
    from rescue_des.city.routing import RoadGraph

    graph = RoadGraph(144, np.array(head), np.array(tail), np.full(len(head), 50.0), xy)
    pocket = np.isin(np.array(head), [0, 1, 12, 13]) ^ np.isin(np.array(tail), [0, 1, 12, 13])
    rng = np.random.default_rng(4)
    blocked_sets = [np.zeros(len(head), bool), rng.random(len(head)) < 0.25, pocket]
    for reach_roads in (0.5, 3.0):
        trees = RouteTrees(graph)
        trees.BOUNDED_FROM_NODES, trees.REACH_FACTOR, trees.REACH_ROADS = 0, 0.5, reach_roads
        trees._min_reach = reach_roads * 50.0
        unreachable = 0
        for i in range(300):
            k = i % len(blocked_sets)
            blocked = blocked_sets[k]
            source, target = (int(x) for x in rng.integers(144, size=2))
            got = trees.route(source, target, bytes([k]), blocked, lambda b=blocked: graph.masked(b))
            assert got == graph.route(source, target, blocked, matrix=graph.masked(blocked))
            unreachable += got is None
        assert trees.widened > 0 and unreachable > 0


def _comms(xy: np.ndarray, keyed: bool) -> Comms:
    return Comms(
        simpy.Environment(),
        Scenario().comms,
        60.0,
        np.random.default_rng(0),
        lambda _m: None,
        lambda *_a: None,
        lambda: xy.copy(),
        lambda: np.arange(len(xy)),
        (lambda: 0) if keyed else None,
    )


def test_shout_reaches_the_same_people_with_the_spatial_index() -> None:
    rng = np.random.default_rng(1)
    xy = rng.random((300, 2)) * 200.0
    xy[:40] = xy[0]  # many people in one building
    xy[41] = [100.0, 100.0]
    xy[40] = [130.0, 100.0]  # exactly at the voice range
    xy[42] = [np.nextafter(130.0, 131.0), 100.0]  # just beyond it
    plain, indexed = _comms(xy, keyed=False), _comms(xy, keyed=True)
    for sender in range(len(xy)):
        assert indexed.within(sender, 30.0) == plain.within(sender, 30.0)
    assert 40 in plain.within(41, 30.0) and 42 not in plain.within(41, 30.0)


def test_everyone_s_earshot_at_once_is_each_shout_s_own() -> None:
    rng = np.random.default_rng(4)
    xy = np.round(rng.random((500, 2)) * 300.0, 1)  # rounded: many exact ties at the range
    xy[:60] = xy[7]
    for range_m in (0.0, 12.5, 30.0):
        got_range, start, index = in_earshot(xy, range_m)
        assert got_range == range_m
        for h in range(len(xy)):
            plain = np.flatnonzero(np.linalg.norm(xy - xy[h], axis=1) <= range_m).tolist()
            assert index[start[h] : start[h + 1]].tolist() == plain


@pytest.mark.slow
def test_a_prepared_city_reused_gives_the_run_of_a_fresh_one(monkeypatch) -> None:
    """Tables kept on the prepared city (fire view factors, sight, refuge distances) are read
    only: the third run on one prepared city is the run on a fresh one, event for event, and a
    run with other fire geometry gets its own weights."""
    from rescue_des import load_scenario, run
    from rescue_des.city.load import load_city
    from rescue_des.city.prepared import prepare_city

    scen = load_scenario(None)

    def fresh():
        return prepare_city(load_city(scen), scen.police.free_police, seed=scen.map.generate.seed)

    shared = fresh()
    digests = [run(scen, seed=3, cycles=40, prepared=shared).digest for _ in range(3)]
    assert digests[0] == digests[2] == run(scen, seed=3, cycles=40, prepared=fresh()).digest
    near = dataclasses.replace(fire_params_for(scen), neighbour_radius=20.0)
    monkeypatch.setattr(engine, "fire_params_for", lambda scenario: near)  # other fire geometry
    assert run(scen, seed=3, cycles=40, prepared=shared).digest == run(scen, seed=3, cycles=40, prepared=fresh()).digest
    assert len([k for k in shared._memo if k[0] == "fire_weights"]) == 2


def _packets(n_roads: int, n_buildings: int) -> list[Packet]:
    rng = np.random.default_rng(2)
    packets = []
    for k in range(30):
        items = []
        for _ in range(int(rng.integers(1, 12))):
            topic = str(rng.choice(["blockade", "cleared", "fire", "buried", "locked", "dead", "rescuing", "unlocked"]))
            seen = float(rng.integers(0, 20)) * 60.0  # often equal times, sometimes older than known
            if topic in ("blockade", "cleared"):
                items.append(Item(topic, int(rng.integers(8)), float(topic == "cleared"), seen=seen))
            elif topic == "fire":
                items.append(Item(topic, int(rng.integers(6)), float(rng.integers(1, 9)), seen=seen))
            elif topic == "buried":
                items.append(Item(topic, int(rng.integers(5)), float(rng.integers(0, 40)), 3, seen=seen))
            elif topic == "locked":
                items.append(Item(topic, int(rng.integers(8)), 1.0, int(rng.integers(3)), seen=seen))
            else:
                items.append(Item(topic, int(rng.integers(5)), 0.0, int(rng.integers(3)), seen=seen))
        if k % 7 == 0:
            items.append(items[0])  # the same fact twice in one message
        packets.append(Packet(items))
    return packets


def _state(belief: Belief) -> tuple:
    return (
        belief.passable.tolist(),
        belief.road_seen.tolist(),
        belief.fieryness.tolist() if belief.fire_row >= 0 else None,
        belief.fire_seen.tolist() if belief.fire_row >= 0 else None,
        belief.version,
        belief.last_opening,
        belief.buried,
        belief.locked,
        belief.requests,
        belief.rescuing,
        belief.dead,
    )


def test_batched_delivery_leaves_every_receiver_as_one_by_one_hearing() -> None:
    one_by_one = Simulation(Scenario(), seed=1)
    batched = Simulation(Scenario(), seed=1)
    receivers = sorted(one_by_one.population.by_human)[::7]  # civilians (no fire rows) and responders
    assert any(one_by_one.population.by_human[h].belief.fire_row < 0 for h in receivers)
    assert any(one_by_one.population.by_human[h].belief.fire_row >= 0 for h in receivers)
    for packet in _packets(one_by_one.city.n_roads, one_by_one.city.n_buildings):
        for h in receivers:
            one_by_one.population.by_human[h].hear(Packet(packet), 0.0)
        hear_all([batched.population.by_human[h] for h in receivers], Packet(packet), 0.0)
    for h in receivers:
        assert _state(batched.population.by_human[h].belief) == _state(one_by_one.population.by_human[h].belief)
    assert any(one_by_one.population.by_human[h].belief.version > 0 for h in receivers)


def test_store_rows_are_the_beliefs_arrays() -> None:
    store = BeliefStore(4, 3, road_rows=2, fire_rows=1)
    a, b = store.belief(0, 0), store.belief(1)
    a.learn_road(2, False, 5.0)
    assert store.passable[0, 2] == 0 and store.passable[1, 2] == -1 and a.version == 1
    assert b.fire_row < 0 and a.fire_row == 0
    store.hear_roads([a, b], np.array([2, 2]), np.array([True, False]), np.array([4.0, 6.0]))
    # the older report is ignored by a, the newer one (blocked) taken by both
    assert store.passable[:, 2].tolist() == [0.0, 0.0] and b.version == 1 and a.version == 1


def test_far_fires_of_a_cycle_are_those_of_the_plain_function() -> None:
    rng = np.random.default_rng(4)
    building_xy = rng.random((500, 2)) * 1000.0
    node_xy = rng.random((60, 2)) * 1000.0
    ignition_cycle = np.full(500, -1, np.int64)
    sight = FarFires(building_xy, 10.0)
    for cycle in range(1, 40):
        new = rng.choice(500, size=5, replace=False)
        ignition_cycle[new[ignition_cycle[new] < 0]] = cycle
        ignited = np.flatnonzero(ignition_cycle >= 0)  # a new array whenever fires start, as in the engine
        for xy in node_xy:
            got = sight.seen_from(xy, ignited, ignition_cycle, cycle)
            assert got.tolist() == far_fires(xy, building_xy, ignited, ignition_cycle, cycle, 10.0).tolist()


def _plain_forget(b: Belief, now: float, horizon: float) -> None:
    """The rule ``Agent.forget_old_blocks`` keeps, computed from scratch."""
    known = np.flatnonzero(b.passable == 0)
    old = known[b.road_seen[known] < now - horizon]
    if len(old):
        b.passable[old] = -1.0
        b.version += 1


def test_doubting_old_blockades_every_cycle_matches_the_plain_rule() -> None:
    """A locked agent asks every cycle which blockades grew old; the kept answer (read again
    only when the blocked set changed or its oldest sighting may have aged) must doubt the
    same roads at the same cycle as reading the arrays each time, whatever it is told and when."""
    from types import SimpleNamespace

    from rescue_des.agents.base import Agent

    rng = np.random.default_rng(7)
    n_roads, dt, horizon = 40, 60.0, 5
    kept, plain = Belief(n_roads, 1), Belief(n_roads, 1)
    agent = Agent.__new__(Agent)
    agent.belief, agent._oldest_block = kept, (-1, -np.inf)
    agent.sim = SimpleNamespace(now=0.0, dt=dt)
    for cycle in range(400):
        now = cycle * dt + 1.0
        agent.sim.now = now
        for _ in range(int(rng.integers(0, 3))):  # sightings, some of them old news told late
            road, ok = int(rng.integers(n_roads)), bool(rng.random() < 0.4)
            seen = now - float(rng.integers(0, 8)) * dt
            for b in (kept, plain):
                b.learn_roads_at(np.array([road]), np.array([ok]), np.array([seen]))
        agent.forget_old_blocks(horizon_cycles=horizon)
        _plain_forget(plain, now, horizon * dt)
        assert np.array_equal(kept.passable, plain.passable), cycle
    assert plain.version > 20


def test_first_blocked_road_of_the_ideal_route_is_kept_only_while_it_holds() -> None:
    from types import SimpleNamespace

    from rescue_des.agents.base import Agent

    city = generate_city(CityParams(buildings=300), seed=3)
    graph = road_graph(city)
    trees = RouteTrees(graph)
    full = graph.matrix(None)
    sim = SimpleNamespace(humans=SimpleNamespace(node=np.zeros(1, np.int64)))
    sim.ideal_route = lambda s, t: trees.route(s, t, b"ideal", None, lambda: full)
    agent = Agent.__new__(Agent)
    agent.sim, agent.h, agent._first_blocked = sim, 0, None
    agent.belief = Belief(city.n_roads, 1)
    rng = np.random.default_rng(2)
    target = int(rng.integers(city.n_nodes))
    for step in range(300):
        if rng.random() < 0.1:
            sim.humans.node[0] = int(rng.integers(city.n_nodes))
        if rng.random() < 0.1:
            target = int(rng.integers(city.n_nodes))
        ideal = graph.route(int(sim.humans.node[0]), target) or []
        if ideal and rng.random() < 0.4:  # news about a road of the ideal route, blocked or open
            agent.belief.learn_road(int(rng.choice(ideal)), bool(rng.random() < 0.4), float(step))
        expected = next((int(r) for r in ideal if agent.belief.passable[r] == 0), None)
        assert agent.first_blocked_on_ideal_route(target) == expected, step


def test_routes_answered_from_the_graph_without_blockades_are_shortest_on_the_belief() -> None:
    """A blocked set that the unblocked shortest route avoids gets that route, with no search; a
    target the unblocked graph cannot reach is unreachable; every answer is a shortest route of
    the belief's graph that uses no blocked road (equal routes may be told apart otherwise)."""
    from rescue_des.city.routing import all_ideal_trees

    city = generate_city(CityParams(buildings=300), seed=5)
    graph = road_graph(city)
    full = graph.matrix(None)
    ideal = all_ideal_trees(graph, full)
    assert ideal is not None and ideal.shape == (city.n_nodes, city.n_nodes)
    from scipy.sparse.csgraph import dijkstra

    for s in (0, city.n_nodes // 2, city.n_nodes - 1):  # each row is the search from that source alone
        assert np.array_equal(ideal[s], dijkstra(full, directed=True, indices=s, return_predecessors=True)[1])
    trees = RouteTrees(graph, ideal_pred=ideal)
    rng = np.random.default_rng(1)
    for _ in range(300):
        blocked = rng.random(city.n_roads) < float(rng.choice([0.01, 0.05, 0.3]))
        source, target = (int(x) for x in rng.integers(city.n_nodes, size=2))
        _shortest_on_the_belief(trees, graph, source, target, blocked)
    assert trees.ideal_answers > 0 and trees.misses > 0


def _shortest_on_the_belief(trees: RouteTrees, graph, source: int, target: int, blocked: np.ndarray):
    """``trees``' answer, checked against a plain search of the belief's graph: unreachable
    alike, else a route as long that uses no blocked road (equal routes may be told apart)."""
    got = trees.route(source, target, np.flatnonzero(blocked).tobytes(), blocked, lambda: graph.masked(blocked))
    plain = graph.route(source, target, blocked, matrix=graph.masked(blocked))
    assert (got is None) == (plain is None)
    if got is not None:
        assert not blocked[got].any()
        assert np.isclose(graph.length[got].sum(), graph.length[plain].sum(), rtol=1e-12, atol=0)
    return got


def test_one_humans_position_is_bit_for_bit_its_row_of_everyones() -> None:
    """``Humans.xy_of`` (Python floats, at every move's start) must give the bits ``xy_at``
    (numpy, for everyone) gives: positions feed earshot and the digest."""
    rng = np.random.default_rng(3)
    n = 200
    t0 = rng.random(n) * 50.0
    t1 = t0 + rng.random(n) * 30.0
    t1[:20] = t0[:20]  # standing still: a zero span
    humans = Humans(
        kind=np.zeros(n, np.int8),
        building=np.full(n, -1),
        node=np.zeros(n, np.int64),
        buried=np.zeros(n),
        carried_by=np.full(n, -1),
        from_xy=rng.random((n, 2)) * 3000.0,
        to_xy=rng.random((n, 2)) * 3000.0,
        t0=t0,
        t1=t1,
    )
    for t in (0.0, 12.345, 33.3, 61.0, 100.0):
        everyone = humans.xy_at(t)
        for h in range(n):
            assert humans.xy_of(h, t).tobytes() == everyone[h].tobytes(), (h, t)


def test_goal_directed_searches_give_shortest_routes_on_the_belief() -> None:
    """Searches toward a target of known open-map distances (the refuges) run on lengths shifted
    by those distances: each answer must still be a shortest route of the belief that uses no
    blocked road, unreachable exactly when the plain search finds no route, bounds widened or not."""
    city = generate_city(CityParams(buildings=600), seed=11)
    graph = road_graph(city)
    goals = [0, city.n_nodes // 3, city.n_nodes - 1]
    distances = graph.distances(goals)
    trees = RouteTrees(graph, goal_distances={g: distances[i] for i, g in enumerate(goals)})
    trees.BOUNDED_FROM_NODES, trees.GOAL_FIRST = 0, 0.01  # every search bounded, and tightly
    rng = np.random.default_rng(2)
    unreachable = 0
    for _ in range(300):
        blocked = rng.random(city.n_roads) < float(rng.choice([0.02, 0.1, 0.35]))
        source, target = int(rng.integers(city.n_nodes)), int(rng.choice(goals))
        got = _shortest_on_the_belief(trees, graph, source, target, blocked)
        if got is not None:
            nodes = [source]
            for r in got:  # a connected walk from the source to the target
                a, b = int(graph.head[r]), int(graph.tail[r])
                assert nodes[-1] in (a, b)
                nodes.append(b if nodes[-1] == a else a)
            assert nodes[-1] == target or source == target
        unreachable += got is None
    assert trees.goal_searches > 100 and trees.widened > 0 and unreachable > 0


def test_answers_kept_from_other_blocked_sets_are_shortest_on_the_belief() -> None:
    """Questions asked again with more, fewer or other roads blocked (a belief that learns and
    doubts blockades) may be answered from an earlier search: a route found with fewer roads
    blocked that avoids the new ones, an earlier "out of reach" with fewer blocked, or a closed
    pocket whose every road out is still blocked. Each answer must be what a plain search gives:
    unreachable alike, else a route as long that uses no blocked road."""
    city = generate_city(CityParams(buildings=300), seed=7)
    graph = road_graph(city)
    trees = RouteTrees(graph)
    rng = np.random.default_rng(2)
    sources = rng.integers(city.n_nodes, size=4).tolist()
    targets = rng.integers(city.n_nodes, size=12).tolist()
    blocked = {s: np.zeros(city.n_roads, bool) for s in sources}
    for _ in range(1500):
        source, target = int(rng.choice(sources)), int(rng.choice(targets))
        b = blocked[source]
        step = rng.random()
        if step < 0.5:  # it learns of blockades
            b |= rng.random(city.n_roads) < 0.03
        elif step < 0.8:  # it doubts some
            b &= rng.random(city.n_roads) < 0.7
        else:  # it starts afresh
            b[:] = rng.random(city.n_roads) < float(rng.choice([0.05, 0.2, 0.4]))
        _shortest_on_the_belief(trees, graph, source, target, b)
    assert trees.pocket_answers > 20 and trees.known_answers - trees.pocket_answers > 20 and trees.misses > 20
