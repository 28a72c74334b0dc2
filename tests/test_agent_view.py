"""Agents see the run through one declared view (``agents.world_api.AgentView``) and change the
world only through ``world.World``'s methods; the simulation is its parts, with no mixins.

The agents' code is read, not run: every name read on the view (``sim.X``, ``self.sim.X`` in
``rescue_des/agents/*.py``) must be one the protocol declares, and nothing is assigned through it.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np

from rescue_des.agents.population import Population
from rescue_des.agents.world_api import AgentView
from rescue_des.engine import Simulation
from rescue_des.scenario import Scenario
from rescue_des.world import World

AGENTS = Path(__file__).resolve().parents[1] / "rescue_des" / "agents"
MAX_MEMBERS = 30
#: what agents may call on the world's parts reached through the view: readers only
HUMANS_READERS = {"xy_of", "xy_at"}


def protocol_members(protocol: type) -> set[str]:
    """The names a protocol declares: its annotated attributes, properties and methods."""
    names = set(inspect.get_annotations(protocol))
    names |= {
        k for k, v in vars(protocol).items() if not k.startswith("_") and (callable(v) or isinstance(v, property))
    }
    return names


def _is_view(node: ast.AST) -> bool:
    """``sim`` or ``self.sim``: the agent's view of the run."""
    if isinstance(node, ast.Name):
        return node.id == "sim"
    return (
        isinstance(node, ast.Attribute)
        and node.attr == "sim"
        and isinstance(node.value, ast.Name)
        and node.value.id == "self"
    )


def _chain(node: ast.AST) -> list[str] | None:
    """``sim.a.b[...].c`` → ["a", "b", "c"]; None when not rooted at the view."""
    names: list[str] = []
    while True:
        if _is_view(node):
            return names[::-1]
        if isinstance(node, ast.Attribute):
            names.append(node.attr)
            node = node.value
        elif isinstance(node, ast.Subscript):
            node = node.value
        else:
            return None


def agent_modules() -> list[tuple[str, ast.Module]]:
    return [(p.name, ast.parse(p.read_text())) for p in sorted(AGENTS.glob("*.py"))]


def names_read() -> dict[str, set[str]]:
    """Name read on the view → the files that read it."""
    out: dict[str, set[str]] = {}
    for name, tree in agent_modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and _is_view(node.value):
                out.setdefault(node.attr, set()).add(name)
    return out


def test_the_view_declares_at_most_thirty_names():
    members = protocol_members(AgentView)
    assert {"now", "world", "humans", "emit"} <= members  # the walk finds properties, fields and methods
    assert len(members) <= MAX_MEMBERS, sorted(members)


def test_agents_read_only_what_the_view_declares():
    read = names_read()
    undeclared = {k: sorted(v) for k, v in read.items() if k not in protocol_members(AgentView)}
    assert not undeclared, f"agents read names the view does not declare: {undeclared}"
    assert len(read) <= MAX_MEMBERS


def test_the_population_is_a_view():
    """The one implementation has every member the agents may read."""
    missing = {m for m in protocol_members(AgentView) if not hasattr(Population, m)}
    sim = Simulation(Scenario(), seed=1, cycles=2)
    missing -= set(vars(sim.population))
    assert not missing


def test_agents_change_the_world_only_through_its_methods():
    world_methods = {k for k, v in vars(World).items() if callable(v) and not k.startswith("_")}
    bad = []
    for name, tree in agent_modules():
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, ast.AugAssign | ast.AnnAssign):
                targets = [node.target]
            while any(isinstance(t, ast.Tuple | ast.List | ast.Starred) for t in targets):  # a, (b, c) = ...
                targets = [e for t in targets for e in (t.elts if isinstance(t, ast.Tuple | ast.List) else [t])]
                targets = [t.value if isinstance(t, ast.Starred) else t for t in targets]
            for t in targets:
                if _chain(t):  # ``sim.x = ...``, ``sim.x.y[i] += ...`` (not ``sim = self.sim``)
                    bad.append(f"{name}:{node.lineno} assigns through the view")
            if isinstance(node, ast.Call):
                chain = _chain(node.func)
                if chain is None or len(chain) < 2:
                    continue
                if chain[0] == "world" and (len(chain) > 2 or chain[1] not in world_methods):
                    bad.append(f"{name}:{node.lineno} calls sim.{'.'.join(chain)}")
                if chain[0] == "humans" and chain[-1] not in HUMANS_READERS:
                    bad.append(f"{name}:{node.lineno} calls sim.{'.'.join(chain)}")
    assert not bad


def test_the_simulation_is_its_parts():
    """No base class but ``object``, at most 250 lines, and nothing attached to it by a run."""
    assert Simulation.__bases__ == (object,)
    lines, _ = inspect.getsourcelines(Simulation)
    assert len(lines) <= 250
    sim = Simulation(Scenario(), seed=1, cycles=3)
    declared = set(vars(sim))
    sim.run()
    assert set(vars(sim)) == declared
    parts = ("world", "physics", "comms", "rewards", "script", "sampler", "population")
    assert all(getattr(sim, p) is not None for p in parts)
    agent = sim.population.agents[0]
    assert agent.sim is sim.population and np.shares_memory(agent.sim.alive, sim.world.alive)
