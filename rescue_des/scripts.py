"""The scenario's script: timed actions (ignite, block, aftershock, channel down/up, set).

Each entry is one SimPy process that waits for its instant, applies the action through the
world's own methods and emits a ``ScriptFired`` event. ``check_script`` runs before the run so
that a script naming a building or road the map lacks fails with the scenario's path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rescue_des import events as ev
from rescue_des.hazards import collapse
from rescue_des.scenario import Scenario, ScriptEntry


@dataclass
class LiveParams:
    """Scenario values a script may change during a run (``set`` actions)."""

    values: dict[str, float | int | bool | str]

    def __getitem__(self, key: str):
        return self.values[key]


class ScriptRunner:
    def __init__(self, scenario: Scenario, live: LiveParams, world, physics, comms, rng, emit: Callable) -> None:
        check_script(scenario, world.city)
        self.scenario, self.live, self.world, self.physics, self.comms = scenario, live, world, physics, comms
        self.rng, self.emit, self.clock = rng, emit, world.clock

    def start(self) -> None:
        """One process per entry of the script, then one per aftershock of the map's own scenario."""
        env = self.clock.env
        for entry in self.scenario.script:
            env.process(self._scripted(entry))
        if self.scenario.map.use_map_aftershocks:
            for cycle, intensity in self.world.city.aftershocks:
                env.process(self._scripted(self.map_aftershock(cycle, intensity), announce=False))

    def _scripted(self, entry: ScriptEntry, announce: bool = True):
        """Apply ``entry`` at its ``at``, or just after the physics of its cycle (so that the action
        is seen in the next sample); ``announce`` emits ``ScriptFired`` (a map's own aftershock is
        not the script's: it emits its ``Aftershock`` only)."""
        clock = self.clock
        yield clock.env.timeout(entry.at if entry.at is not None else entry.cycle * clock.dt + 0.5)
        detail = self.apply_script(entry)
        if announce:
            self.emit(ev.ScriptFired(clock.now, clock.cycle, action=entry.action, detail=detail))

    def map_aftershock(self, cycle: int, rcrs_intensity: float) -> ScriptEntry:
        """An aftershock the map's own scenario file schedules (GML ``scenario:aftershock``): at
        that cycle, just after its physics, a quake over the whole map of the main quake's
        intensity times min(1, RCRS intensity). RCRS's collapse simulator draws the damage
        again at full strength and scales only the new debris by min(1, intensity); here the
        one intensity scales both, as a scripted aftershock does."""
        intensity = self.scenario.disaster.intensity * min(1.0, rcrs_intensity)
        return ScriptEntry(action="aftershock", cycle=cycle, intensity=intensity)

    def apply_script(self, entry: ScriptEntry) -> dict:
        world, city = self.world, self.world.city
        if entry.action == "ignite":
            self.physics.ignite(np.asarray(entry.buildings), "script")
            return {"buildings": list(entry.buildings)}
        if entry.action == "block":
            roads = np.asarray(entry.roads, dtype=np.int64)
            extra = np.zeros(city.n_roads)
            extra[roads] = city.road_width[roads] if entry.width is None else entry.width
            newly = world.roads.add_blocks(extra)
            world.roads_changed()
            return {"roads": roads.tolist(), "newly_impassable": int(newly.sum())}
        if entry.action == "aftershock":
            centre = np.asarray(entry.center) if entry.center is not None else city.node_xy.mean(axis=0)
            radius = entry.radius if entry.radius is not None else np.inf
            inside = np.linalg.norm(city.building_xy - centre, axis=1) <= radius
            cls, brk = collapse.draw_damage(city.building_material, float(entry.intensity), self.rng)
            brk = np.where(inside, brk, 0.0)
            world.brokenness = np.maximum(world.brokenness, brk)
            blocks = self.physics.collapse_blockades(brk, self.rng)
            newly = world.roads.add_blocks(*blocks) if self.scenario.disaster.debris else np.zeros(city.n_roads, bool)
            world.roads_changed()
            damaged = int(np.count_nonzero((cls > 0) & inside))
            self.emit(
                ev.Aftershock(
                    self.clock.now,
                    self.clock.cycle,
                    intensity=float(entry.intensity),
                    damaged_buildings=damaged,
                    new_blocked_roads=int(newly.sum()),
                )
            )
            return {"damaged_buildings": damaged, "newly_impassable": int(newly.sum())}
        if entry.action in ("channel_down", "channel_up"):
            self.comms.set_up(entry.channel, entry.action == "channel_up")
            return {"channel": entry.channel, "up": entry.action == "channel_up"}
        if entry.action == "set":
            self.live.values[entry.key] = entry.value
            if entry.key == "disaster.passage_width":
                world.roads.passage_width = float(entry.value)
                world.roads_changed()
            elif entry.key == "comms.voice.dropout":
                self.comms.dropout["voice"] = float(entry.value)
            elif entry.key == "comms.radio.dropout":
                self.comms.dropout["radio"] = float(entry.value)
            elif entry.key == "comms.radio.failure":
                self.comms.failure = float(entry.value)
            elif entry.key == "comms.radio.budget_bytes":
                self.comms.budget = int(entry.value)
            return {"key": entry.key, "value": entry.value}
        raise AssertionError(entry.action)


def check_script(scenario: Scenario, city) -> None:
    """Every building and road a script names must exist on the map (checked before the run)."""
    from rescue_des.errors import ScenarioError

    source = scenario.source or scenario.name
    for k, entry in enumerate(scenario.script):
        for key, values, n in (("buildings", entry.buildings, city.n_buildings), ("roads", entry.roads, city.n_roads)):
            bad = [v for v in values if v >= n]
            if bad:
                raise ScenarioError(
                    f"key script[{k}].{key}: index {bad[0]} out of range 0..{n - 1} of the map", path=source
                )
