"""What the two papers report (their tables): printed beside our tables, never used in a computation."""

from __future__ import annotations

BELBIC_TABLE_I = {
    "source": "Sharbafi et al., Using Emotional Learning in Rescue Simulation Environment, Table I",
    "setting": "Virtual City, 2 ambulance teams, 4 police forces, 5 fire brigades",
    "runs": [1, 2, 3, 4, 5, 10],
    "score": [47.9, 49.1, 53.5, 53.3, 61.4, 61.9],
}

PRL_TABLES = {
    "source": "Parametric Reinforcement Learning paper, Tables 1 and 2 (15 runs per method)",
    "first": {  # Table 1, Virtual City
        "expert": (92.09, 10.03),  # the MRL team's agent: mean, variance
        "uniform": (91.85, 28.61),  # α = 1
        "prl γ=0.2": (96.52, 19.09),
        "prl γ=0.05": (95.43, 4.16),
    },
    "second": {  # Table 2, VC3
        "expert": (92.1, 4.9),
        "uniform": (90.7, 31.5),
        "prl γ=0.05": (94.8, 3.1),
    },
}
