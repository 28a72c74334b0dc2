"""One simulation: a SimPy environment, the parts of a run, and ``run()``.

Cycle ``t`` starts at ``t × cycle_seconds``. At that instant the processes run in a fixed
order — earthquake (cycle 1 only), fire, damage, score sampling — because SimPy resumes
processes waiting on equal times in the order they were scheduled. Agents act between
cycle starts (their first look is one second after the physics). The model emits typed
events; recording sinks only observe them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Literal

import numpy as np
import simpy

from rescue_des import events as ev
from rescue_des.agents.population import Population
from rescue_des.arguments import check_run, checked_coefficients
from rescue_des.city.cache import check_prepared_for, prepared_city
from rescue_des.city.prepared import PreparedCity
from rescue_des.comms import Comms
from rescue_des.hazards import collapse, fire
from rescue_des.physics import Physics
from rescue_des.result import RunResult
from rescue_des.rewards import REWARD_HORIZON_CYCLES, RewardAccounting
from rescue_des.sampling import ScoreSampler
from rescue_des.scenario import Scenario
from rescue_des.scripts import LiveParams, ScriptRunner, check_script
from rescue_des.seeding import run_generators
from rescue_des.world import HP_START, Clock, World

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["HP_START", "REWARD_HORIZON_CYCLES", "LiveParams", "Simulation", "check_script", "run"]

Responders = Literal["all", "none"]
PoliceMode = str  # a built-in method (police.registry.known_methods()) or a plug-in's spec, "package.module:Class"


class Simulation:
    """One run, made of these parts, each built once here; ``run()`` executes it.

    ``world``       the state that changes and the only ways to change it (``world.World``)
    ``physics``     the earthquake, fire and damage processes (``physics.Physics``)
    ``comms``       the radio and voice channels (``comms.Comms``)
    ``rewards``     the police's reward accounting (``rewards.RewardAccounting``)
    ``script``      the scenario's timed actions (``scripts.ScriptRunner``)
    ``sampler``     the score sampler (``sampling.ScoreSampler``)
    ``population``  the agents, and the run as they see it (``agents.population.Population``);
                    None when nobody responds
    """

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
        emit = self.bus.emit
        self.prepared = prepared or prepared_city(scenario)  # kept from this process's last run of the city
        self.city = self.prepared.city
        self.env = simpy.Environment()
        self.clock = Clock(self.env, self.dt)
        fire_params = fire_params_for(scenario)
        # the values this run takes from its map's kind filled in: what scripts start from and
        # what a recording states
        self._as_run = scenario.with_changes(
            **{"police.clear_rate": clear_rate_for(scenario), "fire.air_loss": fire_params.air_loss}
        )
        self.live = LiveParams({key: _dotted(self._as_run, key) for key in _settable()})

        self.world = world = World(self.prepared, scenario, fire_params, self.clock)
        self.physics = Physics(scenario, self.live, world, self.rng, emit)
        humans, clock = world.humans, self.clock
        self.comms = Comms(
            self.env,
            scenario.comms,
            self.dt,
            self.rng["comms"],
            emit,
            lambda receivers, packet, t: self.population.deliver(receivers, packet, t),
            lambda: humans.xy_at(clock.now),
            lambda: self.population.listening(),
            lambda: (clock.now, humans.placed),
        )
        self.rewards = RewardAccounting(world, self.prepared.paths)
        self.script = ScriptRunner(scenario, self.live, world, self.physics, self.comms, self.rng["script"], emit)
        self.sampler = ScoreSampler(scenario, world, emit, self._sampled)
        self.population: Population | None = None
        if responders == "all":
            self.population = Population(
                env=self.env,
                scenario=scenario,
                live=self.live,
                prepared=self.prepared,
                world=world,
                comms=self.comms,
                rewards=self.rewards,
                emit=emit,
                seed=self.seed,
                police_mode=self.police_mode,
                coefficients=coefficients,
            )

        for process in (self.physics.earthquake, self.physics.fire, self.physics.damage, self.sampler.run):
            self.env.process(process())
        self.script.start()
        if self.population is not None:
            self.population.start()

    # ---- time -------------------------------------------------------------------------
    @property
    def now(self) -> float:
        return self.clock.now

    @property
    def cycle(self) -> int:
        return self.clock.cycle

    @property
    def humans(self):
        """Everyone of the run (``world.humans``): what the recordings start from."""
        return self.world.humans

    @property
    def police(self) -> list:
        """The police forces (none when nobody responds)."""
        return self.population.police if self.population is not None else []

    def emit(self, event: ev.Event) -> None:
        self.bus.emit(event)

    def _sampled(self, cycle: int) -> None:
        if self.progress:
            self.progress(cycle, self.cycles)

    def to_networkx(self) -> nx.MultiGraph:
        """The road graph with the blockades as they are now, for your own analysis (``city.graph_export``)."""
        from rescue_des.city.graph_export import to_networkx

        return to_networkx(self.prepared.city, self.prepared.paths, self.world.roads.block)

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
        self.rewards.finish_learning(self.police)
        wall = time.perf_counter() - start
        return self._result(wall)

    def _result(self, wall: float) -> RunResult:
        samples = self.sampler.samples
        last = samples[-1]
        counts = dict(self.bus.counts)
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
            blocked_roads_start=self.physics.blocked_start,
            blocked_roads_end=last.blocked_roads,
            decisions=counts.get("Decision", 0),
            coefficient_updates=counts.get("CoefficientUpdate", 0),
            messages=counts.get("Message", 0),
            messages_delivered=self.comms.delivered,
            events=self.bus.total,
            wall_s=round(wall, 4),
            digest=self.bus.digest(),
            responders=self.responders,
            police=self.police_mode if self.responders == "all" else "none",
            civilians=int(np.count_nonzero(self.world.is_civilian)),
            humans=int(self.world.humans.n),
            event_counts=counts,
            score_series=[s.score for s in samples],
            civilians_alive_series=[s.civilians_alive for s in samples],
            burnt_series=[s.burnt_buildings for s in samples],
            burning_series=[s.burning_buildings for s in samples],
            blocked_series=[s.blocked_roads for s in samples],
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
