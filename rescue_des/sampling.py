"""The score sampler: once a cycle, right after the physics, the scores and the world's state.

Each sample is a ``ScoreSample`` (kept in ``samples`` for the run's result) and a
``CycleState`` (arrays for the recordings).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rescue_des import events as ev
from rescue_des import score as scoring
from rescue_des.hazards import fire
from rescue_des.world import HP_START, World


class ScoreSampler:
    def __init__(
        self, scenario, world: World, emit: Callable[[ev.Event], None], sampled: Callable[[int], None]
    ) -> None:
        self.scenario, self.world, self.emit = scenario, world, emit
        self.sampled = sampled  # told each sample's cycle (the run's progress)
        self.samples: list[ev.ScoreSample] = []

    def run(self):
        """The process: a sample at every cycle's start, after the physics."""
        clock = self.world.clock
        yield clock.env.timeout(1 * clock.dt)
        while True:
            self.sample()
            self.sampled(clock.cycle)
            yield clock.env.timeout(clock.dt)

    def sample(self) -> ev.ScoreSample:
        world, clock = self.world, self.world.clock
        alive, civ, humans = world.alive, world.is_civilian, world.humans
        counted = civ if self.scenario.disaster.civilians_only_score else np.ones(humans.n, bool)
        hp = np.where(alive, world.damage.hp, 0)
        total_area = world.city.building_total_area
        fier = world.fire_state.fieryness
        legacy = scoring.legacy_score(
            alive[counted],
            hp[counted],
            float(HP_START * np.count_nonzero(counted)),
            fier,
            total_area,
            float(total_area.sum()),
        )
        rsl = scoring.rsl21_score(alive[civ], hp[civ])
        passable = world.passable_now()  # the cache the agents share, dropped whenever roads change
        now, cycle = clock.now, clock.cycle
        sample = ev.ScoreSample(
            now,
            cycle,
            score=float(legacy["score"]),
            score_rsl21=float(rsl),
            humans_alive=int(np.count_nonzero(alive)),
            civilians_alive=int(np.count_nonzero(alive & civ)),
            hp_ratio=float(legacy["hp_ratio"]),
            building_ratio=float(legacy["building_ratio"]),
            burning_buildings=int(np.count_nonzero((fier >= fire.BURNING_HEAVY) & (fier <= fire.BURNING_LITTLE))),
            burnt_buildings=int(np.count_nonzero(fier == fire.BURNT_OUT)),
            blocked_roads=int(np.count_nonzero(~passable)),
        )
        self.samples.append(sample)
        self.emit(
            ev.CycleState(
                now,
                cycle,
                fieryness=fier.astype(np.int8).copy(),
                temperature=fire.temperature(world.fire_state).astype(np.float32),
                block_width=world.roads.block.copy(),
                human_xy=humans.xy_at(now),
                human_hp=hp.astype(np.int32),
                human_buried=humans.buried.copy(),
            )
        )
        self.emit(sample)
        return sample
