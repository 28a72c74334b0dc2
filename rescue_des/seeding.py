"""One seeded ``SeedSequence`` tree per run: a named child per subsystem, no global random state.

Children are spawned in a fixed order, so adding a subsystem at the end never changes the
streams of the others.
"""

from __future__ import annotations

import numpy as np

SUBSYSTEMS = ("earthquake", "fire", "injury", "ignitions", "script", "comms", "agents", "police", "learners")


def run_generators(seed: int) -> dict[str, np.random.Generator]:
    children = np.random.SeedSequence(seed).spawn(len(SUBSYSTEMS))
    return {name: np.random.default_rng(child) for name, child in zip(SUBSYSTEMS, children, strict=True)}


def chain_seed(base_seed: int, run_number: int) -> int:
    """The seed of run ``run_number`` of a learning chain, derived from the scenario's seed."""
    return int(np.random.SeedSequence([base_seed, run_number]).generate_state(1)[0])
