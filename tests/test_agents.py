"""Agents in whole simulations on small hand-built maps (docs/model.md, Agents, Communication, Police).

The tiny city of ``conftest`` (a 3×3 grid of nodes 100 m apart, node k at (100·(k%3), 100·(k//3)),
roads 0–11 of the grid, refuge building 3 with its entrance at node 4) is given a population
and blockades chosen so that the expected outcome follows from the rules: a brigade walled in at
node 4 must be locked; a buried civilian next to an ambulance must be carried to the refuge.
Grid roads: 1 = 0–3, 3 = 1–4, 5 = 3–4, 7 = 4–5, 8 = 4–7.
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from rescue_des.city.model import Population
from rescue_des.city.prepared import PreparedCity, prepare_city
from rescue_des.engine import Simulation
from rescue_des.events import AgentAction, CycleState, Event, Message
from rescue_des.hazards import collapse
from rescue_des.hazards.fire import BURNING_HEAVY, BURNING_LITTLE
from rescue_des.police import features as feat
from rescue_des.scenario import Scenario, load_scenario
from rescue_des.world import CIVILIAN, FIRE_BRIGADE, POLICE_FORCE
from tests.conftest import make_tiny_city

NONE = np.zeros(0, np.int64)


def spy_voice(sim: Simulation) -> list[tuple[int, int, str]]:
    """(cycle, sender, topic) of every item said aloud from now on."""
    said: list[tuple[int, int, str]] = []
    voice = sim.comms.voice

    def spy(sender, items, topic="report"):
        said.extend((sim.cycle, sender, it.topic) for it in items)
        return voice(sender, items, topic)

    sim.comms.voice = spy
    return said


def tiny(
    *,
    civilians=NONE,
    fire_brigades=NONE,
    police_forces=NONE,
    ambulance_teams=NONE,
    fire_points=NONE,
    blocked: tuple[int, ...] = (),
) -> PreparedCity:
    """The tiny city with this population; ``blocked`` roads carry a block as wide as the road."""
    base = make_tiny_city(with_blocks=False)
    blocks = np.zeros(base.n_roads)
    blocks[list(blocked)] = base.road_width[list(blocked)]
    pop = Population(
        civilians=np.asarray(civilians, np.int64),
        fire_brigades=np.asarray(fire_brigades, np.int64),
        police_forces=np.asarray(police_forces, np.int64),
        ambulance_teams=np.asarray(ambulance_teams, np.int64),
        fire_points=np.asarray(fire_points, np.int64),
    )
    return prepare_city(replace(base, population=pop, initial_block_width=blocks), free_police=0, seed=0)


def calm(**changes) -> Scenario:
    """No earthquake damage: the only blockades, burials and fires are those the test sets."""
    return Scenario().with_changes(**{"disaster.intensity": 0.0, **changes})


class Recorder:
    def __init__(self, *kinds: type[Event]) -> None:
        self.kinds = kinds
        self.events: list[Event] = []

    def __call__(self, event: Event) -> None:
        if isinstance(event, self.kinds):
            self.events.append(event)

    def actions(self, agent: int | None = None) -> list[AgentAction]:
        return [e for e in self.events if isinstance(e, AgentAction) and (agent is None or e.agent == agent)]


# ---- a locked agent's request reaches the police ------------------------------------------
@pytest.mark.parametrize("delay", [1.0, 2.5])
def test_locked_brigade_request_reaches_police_and_raises_requests_feature(delay: float) -> None:
    # the brigade stands on node 4 with its four roads blocked; the fire is building 0 (entrance
    # node 0, 70.7 m from node 4: out of water range), so it must walk and cannot
    prepared = tiny(fire_brigades=[4], police_forces=[8], fire_points=[0], blocked=(3, 5, 7, 8))
    rec = Recorder(AgentAction, Message)
    # the fire shows from anywhere at once (far-fire sight of 1 km per cycle): this test is about the request
    scenario = calm(**{"comms.radio.delay_cycles": delay, "perception.far_fire_m_per_cycle": 1000.0})
    sim = Simulation(scenario, seed=1, cycles=12, prepared=prepared, police="none")
    sim.bus.subscribe(rec)
    (brigade,) = [a.h for a in sim.population.agents if a.kind == FIRE_BRIGADE]
    (police,) = sim.police
    assert police.h != brigade

    def requests_feature(road: int) -> tuple[float, float]:
        path = int(prepared.paths.road_path[road])
        counts = sim.population.path_counts(police.belief)
        xy = sim.humans.xy_at(sim.now)[police.h]
        c = feat.features(
            np.array([path]), xy, police.belief, sim.population.path_geometry, counts, prepared.city.building_xy
        )
        return float(c[0, 7]), float(c[0, 4])

    start = sim.population.agents_start_time()
    sim.env.run(until=start + 0.5)
    (locked,) = rec.actions(brigade)
    # locked at its first look, asking for the first road of a shortest way 4 → 0 (via 1 or via 3)
    assert (locked.action, locked.time) == ("locked", start)
    road = locked.target
    assert road in (3, 5)
    assert road not in police.belief.requests and requests_feature(road) == (0.0, 0.0)

    arrival = start + delay * sim.dt
    sim.env.run(until=arrival - 0.5)
    assert police.belief.requests == {}  # not before the channel's delay
    assert requests_feature(road) == (0.0, 0.0)
    sim.env.run(until=arrival + 0.5)
    assert police.belief.requests == {road: {brigade}}
    assert police.belief.locked[brigade][0] == road
    assert police.belief.passable[road] == 0  # and it now knows the road is blocked
    # one request gives 10·(1 − 0.5¹) = 5 for requests and for locked fire brigades
    assert requests_feature(road) == (5.0, 5.0)
    heard = [m for m in rec.events if isinstance(m, Message) and m.sender == brigade and m.status == "delivered"]
    assert heard[0].sent == start and heard[0].time == arrival and heard[0].channel == "radio"

    sim.run()
    # still walled in (no police clears), and it does not ask twice for the same road
    assert sim.humans.node[brigade] == 4
    assert [a.action for a in rec.actions(brigade)] == ["locked"]
    assert police.belief.requests == {road: {brigade}}


# ---- nobody passes a blocked road ---------------------------------------------------------
def _on_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(a + ab * t[:, None] - p, axis=1) <= tol


def test_no_pass_starts_on_a_road_impassable_at_that_time() -> None:
    scenario = Scenario().with_changes(
        **{
            "map.generate.buildings": 200,
            "disaster.intensity": 1.5,
            "population.civilians": 20,
            "population.fire_brigades": 3,
            "population.police_forces": 3,
            "population.ambulance_teams": 2,
            "population.refuges": 2,
            "population.fire_points": 2,
        }
    )
    sim = Simulation(scenario, seed=3, cycles=80)
    city = sim.city
    timeline: list[tuple[float, np.ndarray]] = [(0.0, sim.world.roads.passable().copy())]
    changed_by: set[str] = set()
    rec = Recorder(AgentAction, CycleState)

    def watch(event: Event) -> None:
        rec(event)
        now = sim.world.roads.passable()
        if not np.array_equal(now, timeline[-1][1]):
            timeline.append((event.time, now.copy()))
            changed_by.add(event.kind)

    sim.bus.subscribe(watch)
    sim.run()

    # blockades appear with the earthquake and only police clearing changes them afterwards
    assert changed_by <= {"Earthquake", "RoadCleared"} and "Earthquake" in changed_by
    times = np.array([t for t, _ in timeline])
    passes = [(t, h, r) for r, walks in sim.world.road_walkers.items() for t, h in walks]
    assert passes
    bad = []
    for t, h, r in passes:
        state = timeline[int(np.searchsorted(times, t, side="right")) - 1][1]
        if not state[r]:
            bad.append((t, h, r))
    assert bad == []
    # the run did exercise blockades: some roads were impassable and were walked once cleared
    assert timeline[1][0] == 1 * sim.dt  # the quake of cycle 1
    quake_blocked = ~timeline[1][1]
    assert quake_blocked.sum() >= 5
    assert any(quake_blocked[r] for _, _, r in passes)
    assert any(a.action == "locked" for a in rec.actions())
    walkers = {h for _, h, _ in passes}
    assert any(sim.humans.kind[h] == CIVILIAN for h in walkers)
    assert any(sim.humans.kind[h] != CIVILIAN for h in walkers)
    # nobody acts or moves before cycle 3 (docs/model.md, Time)
    assert min(t for t, _, _ in passes) >= 3 * sim.dt
    assert min(a.cycle for a in rec.actions()) >= 3

    # every cycle, whoever stands between two nodes stands on a road passable at that instant
    a, b = city.node_xy[city.road_head], city.node_xy[city.road_tail]
    for state in (e for e in rec.events if isinstance(e, CycleState)):
        passable = collapse.passable(city.road_width, state.block_width, scenario.disaster.passage_width)
        for xy in state.human_xy:
            at_node = np.any(np.linalg.norm(city.node_xy - xy, axis=1) <= 1e-6)
            in_building = np.any(np.linalg.norm(city.building_xy - xy, axis=1) <= 1e-6)
            if at_node or in_building:
                continue
            on = _on_segment(np.broadcast_to(xy, a.shape), a, b)
            assert on.any(), f"cycle {state.cycle}: {xy} is on no road"
            assert passable[on].any(), f"cycle {state.cycle}: {xy} is on an impassable road"


# ---- an ambulance carries a buried civilian to a refuge -----------------------------------
def test_ambulance_unburies_loads_and_delivers_civilian_to_refuge() -> None:
    # civilian 0 in building 0 (entrance node 0); the ambulance (human 1) waits on node 0;
    # the refuge is building 3, entrance node 4, 200 m away by road
    prepared = tiny(civilians=[0], ambulance_teams=[0])
    city = prepared.city
    rec = Recorder(AgentAction, CycleState)
    sim = Simulation(calm(), seed=1, cycles=16, prepared=prepared, police="none", sinks=[rec])
    civ, amb = 0, 1
    sim.env.run(until=1.5 * sim.dt)  # just after the earthquake (cycle 1)
    assert sim.humans.building[civ] == 0 and sim.humans.buried[civ] == 0  # intensity 0: nobody buried
    sim.humans.buried[civ] = 3.0
    sim.world.damage.collapse[civ] = 10.0  # a serious injury (d₀ = 10, docs/model.md), so refuge care shows

    sim.run()
    acts = rec.actions(amb)
    assert [a.action for a in acts] == ["rescue", "rescue", "rescue", "load", "unload"]
    assert all(a.target == civ for a in acts)
    rescues = acts[:3]
    # one unit of buriedness per cycle, from the first cycle agents may act
    assert [a.detail for a in rescues] == ["buriedness=2", "buriedness=1", "buriedness=0"]
    assert [a.cycle for a in rescues] == [3, 4, 5]
    load, unload = acts[3], acts[4]
    assert load.cycle == 5
    # loading takes a cycle, then 200 m at 40 m per cycle
    assert unload.time == pytest.approx(load.time + sim.dt + 200.0 / (40.0 / 60.0))
    assert unload.detail == "refuge=3"

    assert sim.humans.building[civ] in city.refuges and sim.humans.building[civ] == 3
    assert sim.world.alive[civ] and sim.humans.buried[civ] == 0 and sim.humans.carried_by[civ] == -1
    assert sim.world.carrying == {}
    # while carried it was with the ambulance; the civilian never walked a road itself
    assert all(h != civ for walks in sim.world.road_walkers.values() for _, h in walks)
    # in the refuge the damage stops growing: HP lost per cycle shrinks to nothing
    hp = {e.cycle: int(e.human_hp[civ]) for e in rec.events if isinstance(e, CycleState)}
    loss = {c: hp[c - 1] - hp[c] for c in hp if c - 1 in hp}
    before = [loss[c] for c in range(3, unload.cycle + 1)]
    after = [loss[c] for c in range(unload.cycle + 1, 17)]
    assert min(before) >= 10 and before == sorted(before)  # untreated, a serious injury costs ≥ 10 HP a cycle, growing
    assert after == sorted(after, reverse=True) and after[-1] == 0


# ---- people move at their scenario's [movement] speeds -------------------------------------
@pytest.mark.parametrize("agent_m, civilian_m", [(40.0, 12.0), (333.0, 50.0)])
def test_people_move_at_the_scenario_speeds(agent_m, civilian_m) -> None:
    """An ambulance carries a civilian 200 m at ``agent_m_per_min``; an unhurt civilian walks
    to the refuge at ``civilian_m_per_min``: each road it starts is the last one's length later."""
    prepared = tiny(civilians=[0, 0], ambulance_teams=[0])
    city = prepared.city
    scen = calm(**{"movement.agent_m_per_min": agent_m, "movement.civilian_m_per_min": civilian_m})
    rec = Recorder(AgentAction)
    sim = Simulation(scen, seed=1, cycles=30, prepared=prepared, police="none", sinks=[rec])
    carried, walker = 0, 1
    sim.env.run(until=1.5 * sim.dt)
    sim.humans.buried[carried] = 1.0
    sim.world.damage.collapse[carried] = 10.0
    sim.run()
    acts = {a.action: a for a in rec.actions(2)}
    assert acts["unload"].time == pytest.approx(acts["load"].time + sim.dt + 200.0 / (agent_m / 60.0))
    walks = sorted((t, r) for r, ws in sim.world.road_walkers.items() for t, h in ws if h == walker)
    assert len(walks) >= 2
    for (t0, r0), (t1, _) in itertools.pairwise(walks):
        assert t1 - t0 == pytest.approx(float(city.road_length[r0]) / (civilian_m / 60.0))
    assert sim.humans.building[walker] in city.refuges


def test_a_brigade_refills_at_the_nearer_water_a_hydrant_counting_farther() -> None:
    """Among hydrants the nearest wins; against a refuge a hydrant counts √(10000 / 8000) times
    its distance, so a refuge up to 11.8 % farther still wins."""
    from types import SimpleNamespace

    from rescue_des.hazards.fire import FireParams
    from rescue_des.world import World

    xy = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 95.0], [-111.0, 0.0], [0.0, -113.0]])
    world = SimpleNamespace(fire_params=FireParams(), city=SimpleNamespace(node_xy=xy))

    def nearest(refuges, hydrants):
        world.refuge_nodes, world.hydrant_nodes = np.array(refuges, int), np.array(hydrants, int)
        return World.nearest_water(world, 0)

    assert nearest([], [1, 2]) == (2, 8000.0)  # the nearer of two hydrants
    assert nearest([], [2, 1]) == (2, 8000.0)
    assert nearest([4], [1]) == (1, 8000.0)  # refuge 113 m, hydrant 100 m (111.8): the hydrant
    assert nearest([3], [1]) == (3, 10000.0)  # refuge 111 m: the refuge
    assert nearest([], []) == (None, 0.0)


# ---- a fire brigade lowers the fire's energy ----------------------------------------------
def test_fire_brigade_lowers_fire_energy_against_no_responders() -> None:
    # brigade on node 1, the entrance of building 1, which burns from cycle 1
    prepared = tiny(fire_brigades=[1], fire_points=[1])
    building = 1
    cycles = 12

    with_brigade = Simulation(calm(), seed=4, cycles=cycles, prepared=prepared, police="none")
    rec = Recorder(AgentAction)
    with_brigade.bus.subscribe(rec)
    first = with_brigade.population.agents_start_time()
    with_brigade.env.run(until=first - 0.5)
    assert with_brigade.world.burning_mask()[building]
    e0 = float(with_brigade.world.fire_state.energy[building])
    with_brigade.env.run(until=first + 0.5)
    # the first pour is a full 3000 units on a burning building, with no fire step in between
    assert rec.actions()[0].action == "extinguish" and rec.actions()[0].target == building
    # (each unit removes ``water_energy`` from a burning building: RCRS's 20, docs/model.md, Fire; the model's value is used)
    removed = with_brigade.world.fire_params.max_water_per_cycle * with_brigade.world.fire_params.water_energy
    assert float(with_brigade.world.fire_state.energy[building]) == pytest.approx(e0 - removed)
    with_brigade.run()

    alone = Simulation(calm(), seed=4, cycles=cycles, prepared=prepared, responders="none")
    alone.run()

    pours = [a for a in rec.actions() if a.action == "extinguish"]
    assert pours and all(a.target == building for a in pours)
    water = [float(a.detail.removeprefix("water=")) for a in pours]
    kit = with_brigade.world.fire_params
    assert max(water) <= kit.max_water_per_cycle and sum(water) <= kit.tank_capacity
    assert len({a.cycle for a in pours}) == len(pours)  # at most one pour a cycle
    fs, free = with_brigade.world.fire_state, alone.world.fire_state
    assert fs.energy[building] < free.energy[building]
    assert BURNING_HEAVY <= free.fieryness[building] <= BURNING_LITTLE  # left alone it still burns
    assert not BURNING_HEAVY <= fs.fieryness[building] <= BURNING_LITTLE  # put out
    assert fs.fuel[building] > free.fuel[building]  # and less of it burnt


# ---- determinism --------------------------------------------------------------------------
def test_same_seed_same_digest_on_tiny_map() -> None:
    prepared = prepare_city(make_tiny_city(), free_police=1, seed=0)
    runs = [Simulation(Scenario(), seed=s, cycles=40, prepared=prepared).run() for s in (5, 5, 6)]
    assert runs[0].digest == runs[1].digest
    assert runs[0].score_series == runs[1].score_series and runs[0].event_counts == runs[1].event_counts
    assert runs[0].digest != runs[2].digest


def test_same_seed_same_digest_on_default_scenario() -> None:
    scenario = load_scenario(None)
    runs = [Simulation(scenario, seed=s, cycles=40).run() for s in (1, 1, 2)]
    assert runs[0].digest == runs[1].digest
    assert runs[0].events == runs[1].events and runs[0].score_series == runs[1].score_series
    assert runs[0].digest != runs[2].digest


# ---- a carried civilian moves with the ambulance; a full refuge sends people elsewhere -------
def test_carried_civilian_is_where_its_ambulance_is() -> None:
    prepared = tiny(civilians=[0], ambulance_teams=[0])
    rec = Recorder(CycleState)
    sim = Simulation(calm(), seed=1, cycles=16, prepared=prepared, police="none", sinks=[rec])
    civ, amb = 0, 1
    sim.env.run(until=1.5 * sim.dt)
    sim.humans.buried[civ] = 2.0
    gaps = []
    while sim.env.peek() < 16 * sim.dt:
        sim.env.step()
        if sim.humans.carried_by[civ] == amb:
            xy = sim.humans.xy_at(sim.now)
            gaps.append(float(np.linalg.norm(xy[civ] - xy[amb])))
    assert len(gaps) > 10 and max(gaps) < 1e-6


def test_nearest_refuge_skips_a_full_one() -> None:
    base = tiny(civilians=[0, 1])
    city = replace(base.city, refuges=np.array([3, 2]), refuge_beds=np.array([1, -1]))
    prepared = prepare_city(city, free_police=0, seed=0)
    sim = Simulation(calm(), seed=1, cycles=2, prepared=prepared, police="none")
    node_full, node_free = int(city.building_entrance[3]), int(city.building_entrance[2])
    start = node_full  # standing at the entrance of refuge 3
    assert sim.world.nearest_refuge_node(start) == node_full
    sim.world.enter_refuge(0, 3)  # its only bed is taken
    assert not sim.world.refuge_has_bed(3)
    assert sim.world.nearest_refuge_node(start) == node_free


@pytest.mark.parametrize(("target", "expected"), [("nearest", 0), ("least_fiery", 1)])
def test_fire_brigade_target_rule(target: str, expected: int) -> None:
    """Two known fires: an inferno 50 m away and a fire just heating 300 m away. "nearest"
    takes the inferno; "least_fiery" the young one (two stages = 800 m at the default 400 m)."""
    from types import SimpleNamespace

    from rescue_des.agents.belief import Belief
    from rescue_des.agents.fire_brigade import FireBrigade
    from rescue_des.scenario import Scenario

    scen = Scenario().with_changes(**{"fire_brigades.target": target})
    building_xy = np.array([[50.0, 0.0], [300.0, 0.0], [900.0, 0.0]])
    sim = SimpleNamespace(
        now=0.0,
        scenario=scen,
        city=SimpleNamespace(building_xy=building_xy),
        humans=SimpleNamespace(xy_of=lambda h, t: np.array([0.0, 0.0])),
    )
    fb = FireBrigade.__new__(FireBrigade)
    fb.sim, fb.h = sim, 0
    fb.belief = Belief(1, 3)
    fb.belief.learn_fires(np.array([0, 1, 2]), np.array([3, 1, 0], np.int8), 0.0)  # inferno, heating, unburnt
    assert fb.choose_fire() == expected


# ---- what a belief lets go: helped victims, the dead, agents no longer locked ---------------
def test_a_helped_victim_is_not_brought_back_by_older_news() -> None:
    from rescue_des.agents.belief import Belief

    b = Belief(5, 3)
    assert b.learn_buried(7, 2, 30.0, t=100.0)
    assert b.learn_buried(7, 2, 0.0, t=200.0)  # dug out unhurt, or loaded: needs no ambulance now
    assert 7 not in b.buried
    assert not b.learn_buried(7, 2, 30.0, t=150.0) and 7 not in b.buried  # a report from before
    assert not b.learn_buried(7, 2, 30.0, t=200.0) and 7 not in b.buried  # the same instant: helped wins
    assert b.learn_buried(7, 2, 20.0, t=250.0) and b.buried[7] == (2, 20.0, 250.0)  # newer news


def test_the_dead_and_the_unlocked_leave_the_locked_and_the_requests() -> None:
    from rescue_des.agents.belief import Belief

    b = Belief(5, 3)
    for agent, road in ((7, 3), (8, 3), (9, 4)):
        b.locked[agent] = (road, 0, 10.0)
        b.add_request(road, agent)
    b.learn_dead(7)
    assert 7 not in b.locked and b.requests[3] == {8} and 7 in b.dead
    b.unlock(8)
    assert 8 not in b.locked and 3 not in b.requests
    b.unlock(8)  # twice: nothing left to drop
    b.drop_requests([4])  # road 4 seen open: its request and the agent locked behind it go
    assert b.locked == {} and b.requests == {}


def test_an_agent_locked_behind_another_road_asks_for_that_road_only() -> None:
    """A locked agent that finds itself behind another road asks for that one; its request for the
    first goes, in what the police hear and in its own belief (it stayed counted on the old road
    for the rest of the run, and the police's requests feature counted it twice)."""
    from rescue_des.agents.belief import Belief
    from rescue_des.comms import Item, Packet

    prepared = tiny(ambulance_teams=[0], police_forces=[0])
    sim = Simulation(calm(), seed=1, cycles=2, prepared=prepared, police="none")
    team, police = sim.population.agents
    police.hear(Packet([Item("clear_request", 3, 3.0, team.h, seen=100.0)]), 100.0)
    police.hear(Packet([Item("clear_request", 4, 3.0, team.h, seen=160.0)]), 160.0)
    assert police.belief.requests == {4: {team.h}} and police.belief.locked[team.h][0] == 4
    police.hear(Packet([Item("locked", 3, 3.0, team.h, seen=130.0)]), 190.0)  # older news, late
    assert police.belief.requests == {4: {team.h}} and police.belief.locked[team.h][0] == 4
    b = Belief(5, 3)
    b.note_locked(7, 3, 0, 10.0)
    b.note_locked(8, 3, 0, 10.0)
    b.note_locked(7, 4, 0, 20.0)
    assert b.requests == {3: {8}, 4: {7}}
    team.belief.add_request(3, team.h)
    team.locked_road = 3
    team.first_blocked_on_ideal_route = lambda target: 4
    list(team.be_locked(0))  # its own turn: locked behind road 4 now
    assert team.locked_road == 4 and team.belief.requests == {4: {team.h}}


def test_an_agent_says_what_is_new_before_it_walks_on(monkeypatch) -> None:
    """What an agent has to say when it sets off (unlocked; a blockade it just met) goes before
    it walks: a civilian that said "unlocked" only after its next road was 30 m and more away,
    out of earshot of those it had told it was locked. At every start of a walk, an agent's
    outbox is empty or it has already spoken in this cycle (once a cycle)."""
    from rescue_des.agents.base import Agent

    late: list[tuple[int, int]] = []
    original = Agent.walk_road

    def walk_road(self, road):
        if self.outbox and self._last_flush != self.sim.cycle:
            late.append((self.h, self.sim.cycle))
        return original(self, road)

    monkeypatch.setattr(Agent, "walk_road", walk_road)
    sim = Simulation(load_scenario(None), seed=1, cycles=120, police="uniform")
    sim.run()
    walked = sum(len(v) for v in sim.world.road_walkers.values())
    assert walked > 500
    assert [(h, c) for h, c in late if sim.humans.kind[h] != POLICE_FORCE] == []


def test_no_dead_agent_counts_as_locked_on_a_path() -> None:
    from rescue_des.agents.belief import Belief

    prepared = tiny(ambulance_teams=[0])
    sim = Simulation(calm(), seed=1, cycles=2, prepared=prepared, police="none")
    team = sim.population.agents[0].h
    b = Belief(prepared.city.n_roads, prepared.city.n_buildings)
    b.locked[team] = (0, int(sim.humans.kind[team]), 10.0)  # the team, locked behind road 0
    assert sim.population.path_counts(b).sum() == 1.0
    b.dead.add(team)  # an old "locked" heard after its death
    assert sim.population.path_counts(b).sum() == 0.0


def test_a_loaded_victim_is_forgotten_by_every_team() -> None:
    """Two teams dig out one civilian; the one that loads it says so, and the other, finding the
    person gone, forgets them at once, not only when the unloaded civilian is seen in the refuge
    (a team kept a victim another had loaded, and old reports brought the victim back, so teams
    went to empty buildings and idled there)."""
    prepared = tiny(civilians=[0], ambulance_teams=[0, 1])
    rec = Recorder(AgentAction)
    sim = Simulation(calm(), seed=1, cycles=40, prepared=prepared, police="none", sinks=[rec])
    victim = 0
    sim.env.run(until=1.5 * sim.dt)
    sim.humans.buried[victim] = 12.0
    sim.world.damage.collapse[victim] = 10.0
    teams = [a for a in sim.population.agents if a.h in (1, 2)]
    while not any(a.action == "load" for t in teams for a in rec.actions(t.h)):
        sim.env.run(until=sim.env.now + sim.dt)
    (load,) = [a for t in teams for a in rec.actions(t.h) if a.action == "load"]
    sim.env.run(until=load.time + 2 * sim.dt)  # the load's report has arrived; the unload is far off
    assert all(victim not in t.belief.buried for t in teams)
    assert not any(a.action == "unload" for t in teams for a in rec.actions(t.h))
    diggers = {a.agent for t in teams for a in rec.actions(t.h) if a.action == "rescue"}
    assert diggers == {1, 2}  # both teams dug: the other one had the victim in its belief
    sim.run()
    after = [a for t in teams for a in rec.actions(t.h) if a.time > load.time and a.target == victim]
    assert [a.action for a in after] == ["unload"]


def test_a_digging_team_says_again_that_it_is_rescuing() -> None:
    """Other teams count a team as busy for ten cycles after they last heard it say so; a team
    digging for longer says it again every ``RESCUING_EVERY`` cycles (it said it once, when it
    chose, so after ten cycles more teams came than the person needed)."""
    from rescue_des.agents.ambulance import RESCUING_EVERY, AmbulanceTeam

    prepared = tiny(civilians=[0], ambulance_teams=[0])
    rec = Recorder(AgentAction)
    sim = Simulation(calm(), seed=1, cycles=40, prepared=prepared, police="none", sinks=[rec])
    said: list[int] = []
    original = AmbulanceTeam.tell

    def tell(self, item):
        if item.topic == "rescuing":
            said.append(self.sim.cycle)
        original(self, item)

    sim.env.run(until=1.5 * sim.dt)
    sim.humans.buried[0] = 25.0
    AmbulanceTeam.tell = tell
    try:
        sim.run()
    finally:
        AmbulanceTeam.tell = original
    digs = [e.cycle for e in rec.events if e.action == "rescue"]
    assert len(digs) == 25
    assert said[0] <= digs[0] and max(b - a for a, b in itertools.pairwise(said)) <= RESCUING_EVERY
    assert said[-1] > digs[-1] - RESCUING_EVERY


@pytest.mark.slow
def test_a_team_on_its_way_says_again_that_it_is_rescuing_and_a_locked_one_does_not(monkeypatch) -> None:
    """Others count a team busy for ten cycles after they last heard it; a trip to a victim often
    takes longer (21 cycles on average on the default city), so on its way a team says it again
    every ``RESCUING_EVERY`` cycles; a locked team cannot come and says nothing (it used to claim
    its victim anew every cycle while stuck)."""
    from rescue_des.agents.ambulance import RESCUING_EVERY, AmbulanceTeam

    said: dict[int, list[tuple[int, int, bool, bool]]] = {}  # team → (cycle, victim, locked, on its way)
    original = AmbulanceTeam.tell

    def tell(self, item):
        if item.topic == "rescuing":
            sim = self.sim
            away = self.node != int(sim.city.building_entrance[sim.humans.building[item.subject]])
            said.setdefault(self.h, []).append((sim.cycle, item.subject, self.locked_road is not None, away))
        original(self, item)

    monkeypatch.setattr(AmbulanceTeam, "tell", tell)
    sim = Simulation(load_scenario(None), seed=1, cycles=300, police="uniform")
    sim.run()
    claims = [c for team in said.values() for c in team]
    assert len(claims) > 50
    assert not any(locked for _, _, locked, _ in claims)
    again = [(a, b) for team in said.values() for a, b in itertools.pairwise(team) if a[1] == b[1]]
    assert again and min(b[0] - a[0] for a, b in again) >= RESCUING_EVERY  # when due, not more often
    assert any(a[3] and b[3] for a, b in again)  # said again on the way, before it got there


def test_a_locked_civilian_says_unlocked_when_it_walks_again() -> None:
    """A civilian shut in by debris shouts "locked"; once the road is open and it walks on it
    says "unlocked" (it never did, so the police went on counting it where it had been)."""
    prepared = tiny(civilians=[0], blocked=(0, 1))  # both roads out of node 0
    sim = Simulation(calm(), seed=1, cycles=50, prepared=prepared, police="none")
    said = spy_voice(sim)
    sim.env.run(until=10.5 * sim.dt)
    assert any(t == "locked" for _, _, t in said) and not any(t == "unlocked" for _, _, t in said)
    sim.world.roads.clear(0, 1e9)
    sim.world.roads_changed()
    sim.run()
    topics = [t for _, _, t in said]
    assert "unlocked" in topics and topics.index("unlocked") > topics.index("locked")
    assert sim.humans.building[0] in prepared.city.refuges


def test_what_the_radio_share_leaves_over_goes_at_the_next_flush() -> None:
    """An agent sends its share of the radio budget a cycle; the items past it wait for its next
    flush, in their order (they were dropped: on vc2006 reports of buried people among them)."""
    from rescue_des.comms import Item

    prepared = tiny(fire_brigades=[0, 1])  # two, so that a share of 160 B fits with its header
    sim = Simulation(calm(**{"comms.radio.budget_bytes": 160}), seed=1, cycles=6, prepared=prepared, police="none")
    sent: list[list[int]] = []
    radio = sim.comms.radio

    def spy(sender, items, topic="report"):
        sent.append([it.subject for it in items])
        return radio(sender, items, topic)

    sim.comms.radio = spy
    sim.env.run(until=3.5 * sim.dt)
    agent = sim.population.agents[0]
    share = max(1, (sim.comms.budget // 8) // sim.population.n_agents)
    agent.outbox = [Item("buried", 100 + k, 5.0, 0, seen=sim.now) for k in range(2 * share + 3)]
    sent.clear()
    agent.flush(force=True)
    assert sent == [list(range(100, 100 + share))]
    assert [it.subject for it in agent.outbox] == list(range(100 + share, 100 + 2 * share + 3))
