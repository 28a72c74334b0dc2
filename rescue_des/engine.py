"""One simulation: a SimPy environment with one thin process per periodic concern.

Cycle ``t`` starts at ``t × cycle_seconds``. At that instant the processes run in a fixed
order — earthquake (cycle 1 only), fire, damage, score sampling — because SimPy resumes
processes waiting on equal times in the order they were scheduled. Agents act between
cycle starts (their first look is one second after the physics). The model emits typed
events; recording sinks only observe them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
import simpy

from rescue_des import events as ev
from rescue_des import score as scoring
from rescue_des.agents.world_api import AgentWorldAPI
from rescue_des.arguments import check_run, checked_coefficients
from rescue_des.city.cache import check_prepared_for, prepared_city
from rescue_des.city.prepared import PreparedCity
from rescue_des.comms import Comms
from rescue_des.hazards import collapse, fire, injury
from rescue_des.result import RunResult
from rescue_des.rewards import REWARD_HORIZON_CYCLES, RewardAccounting
from rescue_des.sampling import HP_START, ScoreSampler
from rescue_des.scenario import Scenario
from rescue_des.scripts import ScriptRunner, check_script
from rescue_des.seeding import run_generators
from rescue_des.world import CIVILIAN, FIRE_BRIGADE, KIND_NAMES, Humans, Roads, make_humans

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["HP_START", "REWARD_HORIZON_CYCLES", "LiveParams", "Simulation", "check_script", "run"]

Responders = Literal["all", "none"]
PoliceMode = Literal["uniform", "expert", "fixed", "belbic", "prl", "none"]


@dataclass
class LiveParams:
    """Scenario values a script may change during a run (``set`` actions)."""

    values: dict[str, float | int | bool | str]

    def __getitem__(self, key: str):
        return self.values[key]


class Simulation(AgentWorldAPI, RewardAccounting, ScriptRunner, ScoreSampler):
    """Builds the world and the processes of one run; ``run()`` executes it.

    The concerns live in modules named for them and are mixed in here: the agents' world API
    (``agents.world_api``), the police's reward accounting (``rewards``), the script runner
    (``scripts``) and the score sampler (``sampling``); this module keeps the world's state,
    the periodic physics and the run itself."""

    def __init__(
        self,
        scenario: Scenario,
        seed: int | None = None,
        cycles: int | None = None,
        responders: Responders = "all",
        police: PoliceMode | None = None,
        prepared: PreparedCity | None = None,
        coefficients: dict | None = None,
        sinks: Iterable[ev.Sink] = (),
        progress: Callable[[int, int], None] | None = None,
        fire_params: fire.FireParams | None = None,
    ) -> None:
        scenario = check_run(scenario, seed, cycles, responders, police)
        coefficients = checked_coefficients(coefficients, police or scenario.police.coefficients)
        if prepared is not None and not isinstance(prepared, PreparedCity):
            raise TypeError(
                f"prepared must be a PreparedCity (city.cache.prepared_city) or None, not {type(prepared).__name__}"
            )
        if prepared is not None:
            check_prepared_for(prepared, scenario)
        self._ran = False
        self.scenario = scenario
        self.seed = scenario.run.seed if seed is None else int(seed)
        self.cycles = scenario.run.cycles if cycles is None else int(cycles)
        self.dt = scenario.run.cycle_seconds
        self.responders = responders
        self.police_mode: PoliceMode = police or scenario.police.coefficients
        self.progress = progress
        self.rng = run_generators(self.seed)
        self.bus = ev.EventBus()
        for sink in sinks:
            self.bus.subscribe(sink)
        self.prepared = prepared or prepared_city(scenario)  # kept from this process's last run of the city
        city = self.prepared.city
        self.city = city
        self.env = simpy.Environment()
        self.fire_params = fire_params or fire_params_for(scenario)
        # the values this run takes from its map's kind filled in: what scripts start from and
        # what a recording states
        self._as_run = scenario.with_changes(
            **{"police.clear_rate": clear_rate_for(scenario), "fire.air_loss": self.fire_params.air_loss}
        )
        self.live = LiveParams({key: _dotted(self._as_run, key) for key in _settable()})

        # buildings
        self.non_flammable = city.special_buildings()
        self.fire_state = fire.init_fire(
            city.building_ground_area,
            city.building_floors,
            city.building_material,
            self.non_flammable,
            self.fire_params,
        )
        fp = self.fire_params
        self.fire_weights = self.prepared.memo(
            ("fire_weights", fp.neighbour_radius, fp.sectors, fp.min_distance),
            lambda: fire.neighbour_weights(city.building_xy, city.building_ground_area, city.building_perimeter, fp),
        )
        self.wall_area = fire.wall_area(city.building_perimeter, city.building_floors, self.fire_params)
        self.total_area = city.building_total_area
        self.fieryness_weight = scoring.FIERYNESS_WEIGHT
        self.brokenness = np.zeros(city.n_buildings)
        self.ignition_cycle = np.full(city.n_buildings, -1, np.int64)  # first cycle on fire, -1 never
        self.ignited = np.zeros(0, np.int64)
        self.refuge_mask = np.zeros(city.n_buildings, bool)
        self.refuge_mask[city.refuges] = True

        # roads and people
        self.roads = Roads(city.road_width.astype(float), city.road_length.astype(float))
        self.roads.passage_width = scenario.disaster.passage_width
        self.roads.lanes = collapse.lanes_for(scenario.disaster.passage, city.road_lanes)
        self.humans: Humans = make_humans(self.prepared)
        self.damage = injury.DamageState.new(self.humans.n, hp=HP_START)
        self.alive = np.ones(self.humans.n, bool)
        self.is_civilian = self.humans.kind == CIVILIAN
        self.blocked_start = 0
        self.samples: list[ev.ScoreSample] = []
        self.agents: list = []
        self.learners: dict = {}
        self.coefficients_in = coefficients
        self.carrying: dict[int, int] = {}
        self._passable_cache: np.ndarray | None = None
        self._occupants: dict[int, list[int]] | None = None
        self._beds: np.ndarray | None = None  # per refuge node: a refuge there has a free bed
        self._beds_before: np.ndarray | None = None
        self._nearest_refuge: dict[int, int] = {}  # node → nearest refuge node, while the free beds stay
        self._far_fires = None  # perception.FarFires, made when an agent first looks
        self.refuge_nodes, self.refuge_node_distance = self.prepared.refuge_distances()
        self.hydrant_nodes = np.unique(city.road_head[city.hydrants]).astype(np.int64)
        self.refuges_at_node = {
            int(n): [int(r) for r in city.refuges if city.building_entrance[r] == n] for n in self.refuge_nodes
        }
        beds = city.refuge_beds if city.refuge_beds is not None else np.full(len(city.refuges), -1)
        self.refuge_capacity = {int(r): int(b) for r, b in zip(city.refuges, beds, strict=True)}
        self.by_human: dict = {}
        self.police: list = []
        self.n_agents = 0
        self.cleared_log: list[tuple[float, int, int, int]] = []  # (time, police, path, requesters)
        self.road_walkers: dict[int, list[tuple[float, int]]] = {}  # road → (time, human) of every pass
        self.comms = Comms(
            self.env,
            scenario.comms,
            self.dt,
            self.rng["comms"],
            self.emit,
            self._deliver_all,
            lambda: self.humans.xy_at(self.now),
            lambda: np.fromiter(self.by_human_agents(), dtype=np.int64),
            lambda: (self.now, self.humans.placed),
        )

        for process in (self._earthquake, self._fire, self._damage, self._score):
            self.env.process(process())
        check_script(scenario, city)
        for entry in scenario.script:
            self.env.process(self._scripted(entry))
        if scenario.map.use_map_aftershocks:
            for cycle, intensity in city.aftershocks:
                self.env.process(self._scripted(self.map_aftershock(cycle, intensity), announce=False))
        if responders == "all":
            from rescue_des.agents.population import start_agents

            start_agents(self)

    # ---- time -------------------------------------------------------------------------
    @property
    def now(self) -> float:
        return float(self.env.now)

    @property
    def cycle(self) -> int:
        return int(self.env.now // self.dt)

    def emit(self, event: ev.Event) -> None:
        self.bus.emit(event)

    # ---- periodic physics ---------------------------------------------------------------
    def _earthquake(self):
        yield self.env.timeout(1 * self.dt)
        intensity = self.scenario.disaster.intensity
        rng = self.rng["earthquake"]
        city = self.city
        damage_class, self.brokenness = collapse.draw_damage(city.building_material, intensity, rng)
        if city.initial_block_width is not None and self.scenario.map.use_map_blockades:
            blocks = (city.initial_block_width,)
        else:
            blocks = self.collapse_blockades(self.brokenness, rng)
        if self.scenario.disaster.debris:
            self.roads.set_blocks(*blocks)
        self.roads_changed()
        self.blocked_start = int(np.count_nonzero(~self.roads.passable()))
        inside = self.humans.building >= 0
        idx = np.flatnonzero(inside)
        b = self.humans.building[idx]
        mat, brk = city.building_material[b], self.brokenness[b]
        buried = collapse.buriedness(mat, brk, rng).astype(float)
        buried[self.refuge_mask[b]] = 0.0
        self.humans.buried[idx] = buried
        is_agent = self.humans.kind[idx] != CIVILIAN
        d0 = collapse.initial_injury(mat, brk, is_agent, rng)
        d0[self.refuge_mask[b]] = 0.0
        bury0 = np.where(buried > 0, collapse.bury_injury(is_agent, rng), 0.0)
        collapse_damage, bury_damage = self.damage.collapse.copy(), self.damage.bury.copy()
        collapse_damage[idx] += d0
        bury_damage[idx] += bury0
        self.damage = replace(self.damage, collapse=collapse_damage, bury=bury_damage)
        self.emit(
            ev.Earthquake(
                self.now,
                self.cycle,
                intensity=intensity,
                damaged_buildings=int(np.count_nonzero(damage_class > 0)),
                blocked_roads=self.blocked_start,
                buried_humans=int(np.count_nonzero(self.humans.buried > 0)),
                brokenness=self.brokenness.copy(),
            )
        )

    def collapse_blockades(self, brokenness: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        city = self.city
        return collapse.blockades_with_length(
            city.road_head,
            city.road_tail,
            city.road_width,
            city.node_xy,
            city.building_xy,
            city.building_entrance,
            city.building_floors,
            brokenness,
            rng,
            facing=np.sqrt(city.building_ground_area),
            road_length=city.road_length,
        )

    def _fire(self):
        yield self.env.timeout(1 * self.dt)
        points = self.city.population.fire_points
        if len(points):
            self.ignite(points, "fire_point")
        # RCRS RandomIgnitionModel: a Poisson number of ignitions per cycle, each the next still
        # unburnt building of one random order drawn at the start; so runs of a seed that differ
        # only in what the responders did meet the same ignitions at the same times.
        rng = self.rng["ignitions"]
        order = iter(rng.permutation(self.city.n_buildings).tolist())
        while True:
            k = int(rng.poisson(float(self.live["disaster.random_ignition_rate"])))
            chosen: list[int] = []
            while len(chosen) < k and (b := next(order, None)) is not None:
                if self.fire_state.fieryness[b] == 0 and not self.non_flammable[b]:
                    chosen.append(b)
            if chosen:
                self.ignite(np.asarray(chosen), "random")
            self.fire_state = fire.step(
                self.fire_state, self.fire_weights, self.wall_area, self.fire_params, self.rng["fire"]
            )
            self.note_ignitions()
            yield self.env.timeout(self.dt)

    def note_ignitions(self) -> None:
        """Remember the cycle each building first caught fire (what far-fire sight needs)."""
        new = np.flatnonzero(self.burning_mask() & (self.ignition_cycle < 0))
        if len(new):
            self.ignition_cycle[new] = self.cycle
            self.ignited = np.flatnonzero(self.ignition_cycle >= 0)

    def burning_mask(self) -> np.ndarray:
        f = self.fire_state.fieryness
        return (f >= fire.BURNING_HEAVY) & (f <= fire.BURNING_LITTLE)

    def ignite(self, buildings: np.ndarray, cause: str) -> None:
        buildings = np.asarray(buildings, dtype=np.int64)
        buildings = fire.ignitable(self.fire_state, buildings[~self.non_flammable[buildings]])
        if len(buildings) == 0:
            return
        self.fire_state = fire.ignite(self.fire_state, buildings, self.fire_params)
        self.note_ignitions()
        self.emit(ev.Ignition(self.now, self.cycle, buildings=tuple(int(b) for b in buildings), cause=cause))

    def _damage(self):
        yield self.env.timeout(1 * self.dt)
        while True:
            h = self.humans
            inside = h.building >= 0
            in_refuge = inside & self.refuge_mask[np.maximum(h.building, 0)]
            burning = self.burning_mask()
            in_burning = inside & burning[np.maximum(h.building, 0)]
            rng = self.rng["injury"]
            burns = collapse.fire_injury(h.kind != CIVILIAN, h.kind == FIRE_BRIGADE, rng)
            self.damage = injury.step_damage(
                self.damage, in_refuge, np.where(in_burning, burns, 0.0), rng, injury.InjuryParams()
            )
            died = self.alive & (self.damage.hp <= 0)
            for k in np.flatnonzero(died):
                cause = "fire" if in_burning[k] else ("buried" if h.buried[k] > 0 else "injury")
                self.emit(
                    ev.HumanDied(self.now, self.cycle, human=int(k), kind_of_human=KIND_NAMES[h.kind[k]], cause=cause)
                )
            if died.any():
                self.alive &= ~died
                self._beds = None
            yield self.env.timeout(self.dt)

    def to_networkx(self) -> nx.MultiGraph:
        """The road graph with the blockades as they are now, for your own analysis (``city.graph_export``)."""
        from rescue_des.city.graph_export import to_networkx

        return to_networkx(self.prepared.city, self.prepared.paths, self.roads.block)

    def scenario_as_run(self) -> Scenario:
        """The scenario with the values this run took from its map's kind filled in (clear rate,
        air loss), so that a recording states what ran and re-runs the same from its scenario."""
        return self._as_run

    # ---- the run ------------------------------------------------------------------------
    def run(self) -> RunResult:
        if self._ran:
            raise RuntimeError("this Simulation has run already: make a new one for another run")
        self._ran = True
        start = time.perf_counter()
        self.env.run(until=self.cycles * self.dt + 1.0)
        self.finish_learning()
        wall = time.perf_counter() - start
        return self._result(wall)

    def _result(self, wall: float) -> RunResult:
        last = self.samples[-1]
        counts = dict(self.bus.counts)
        messages = counts.get("Message", 0)
        return RunResult(
            scenario=self.scenario.name,
            seed=self.seed,
            cycles=self.cycles,
            score=round(last.score, 6),
            score_rsl21=round(last.score_rsl21, 6),
            humans_alive=last.humans_alive,
            civilians_alive=last.civilians_alive,
            hp_ratio=round(last.hp_ratio, 6),
            building_ratio=round(last.building_ratio, 6),
            burnt_buildings=last.burnt_buildings,
            burning_buildings=last.burning_buildings,
            blocked_roads_start=self.blocked_start,
            blocked_roads_end=last.blocked_roads,
            decisions=counts.get("Decision", 0),
            coefficient_updates=counts.get("CoefficientUpdate", 0),
            messages=messages,
            messages_delivered=self.comms.delivered,
            events=self.bus.total,
            wall_s=round(wall, 4),
            digest=self.bus.digest(),
            responders=self.responders,
            police=self.police_mode if self.responders == "all" else "none",
            civilians=int(np.count_nonzero(self.is_civilian)),
            humans=int(self.humans.n),
            event_counts=counts,
            score_series=[s.score for s in self.samples],
            civilians_alive_series=[s.civilians_alive for s in self.samples],
            burnt_series=[s.burnt_buildings for s in self.samples],
            burning_series=[s.burning_buildings for s in self.samples],
            blocked_series=[s.blocked_roads for s in self.samples],
            coefficients=self.export_coefficients(),
        )

    def export_coefficients(self) -> dict | None:
        """α and learner state of every police, keyed by police index (the coefficient store's body)."""
        if not self.police:
            return None
        return {"method": self.police_mode, "police": {str(p.index): p.learner.state() for p in self.police}}


def _settable() -> list[str]:
    from rescue_des.scenario import SETTABLE_KEYS

    return sorted(SETTABLE_KEYS)


def _dotted(scenario: Scenario, key: str):
    node = scenario
    for part in key.split("."):
        node = getattr(node, part)
    return node


def run(scenario: Scenario, seed: int | None = None, **kwargs) -> RunResult:
    """Run one simulation; keyword arguments as ``Simulation``."""
    return Simulation(scenario, seed=seed, **kwargs).run()


def clear_rate_for(scenario: Scenario) -> float:
    """m² of blockade a police clears per cycle: the scenario's ``[police] clear_rate``, else the
    one for its map's kind (hazards/collapse.py: RCRS's on maps from files, ours on generated ones)."""
    rate = scenario.police.clear_rate
    if rate is None:
        generated = scenario.map.format == "generated"
        rate = collapse.GENERATED_CITY_CLEAR_RATE if generated else collapse.RCRS_CLEAR_RATE
    return float(rate)


def fire_params_for(scenario: Scenario) -> fire.FireParams:
    """The fire model's figures for a scenario: its ``[fire] air_loss``, else the one calibrated
    for its map's kind (hazards/fire.py: generated cities have coarser footprints than RCRS maps)."""
    air_loss = scenario.fire.air_loss
    if air_loss is None:
        generated = scenario.map.format == "generated"
        air_loss = fire.GENERATED_CITY_AIR_LOSS if generated else fire.FireParams().air_loss
    return fire.FireParams(air_loss=air_loss)
