"""The package's layers, read off its imports: no cycle between its packages, the lower ones
import nothing of the higher, and ``import rescue_des`` loads nothing until a name is used.

The graph is built from the source (every ``import``, also those inside functions, which run
when called), with ``from rescue_des import x`` resolved to the submodule ``x``. A group is a
subpackage (``agents``, ``city``, ...) or a top-level module (``engine``, ``world``, ...).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parents[1] / "rescue_des"
PACKAGES = sorted(p.name for p in ROOT.iterdir() if (p / "__init__.py").exists())
#: group → the groups it must not import
FORBIDDEN = {
    "hazards": {"agents", "police", "record", "rl", "cli"},
    "city": {"agents", "police", "record", "rl", "cli"},
    "police": {"agents"},
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(module: str, path: Path, modules: dict[str, Path]) -> set[str]:
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add(sub if sub in modules else base)
    return {m for m in found if m in modules and m != "rescue_des"}


def group(module: str) -> str:
    return module.split(".")[1]


def module_graph() -> nx.DiGraph:
    modules = _modules()
    graph = nx.DiGraph()
    for module, path in modules.items():
        if module == "rescue_des":
            continue
        graph.add_node(module)
        for target in _imports(module, path, modules):
            graph.add_edge(module, target)
    return graph


def group_graph() -> nx.DiGraph:
    graph = nx.DiGraph()
    for a, b in module_graph().edges:
        if group(a) != group(b):
            graph.add_edge(group(a), group(b))
    return graph


def test_the_graph_sees_the_imports():
    modules = module_graph()
    assert modules.has_edge("rescue_des.engine", "rescue_des.world")
    assert modules.has_edge("rescue_des.agents.base", "rescue_des.comms")
    assert {"agents", "city", "hazards", "police", "record", "rl"} <= set(PACKAGES)


def test_no_cycle_between_packages():
    """No package imports one that imports it back (through any of their modules)."""
    packages = group_graph().subgraph(PACKAGES)
    assert list(nx.simple_cycles(packages)) == []


def test_no_import_cycle_crosses_a_group():
    """Modules that import each other, directly or round a loop, are of one group."""
    loops = [sorted(c) for c in nx.strongly_connected_components(module_graph()) if len({group(m) for m in c}) > 1]
    assert not loops


@pytest.mark.parametrize("lower", sorted(FORBIDDEN))
def test_lower_layers_import_nothing_of_the_higher(lower):
    bad = sorted((a, b) for a, b in module_graph().edges if group(a) == lower and group(b) in FORBIDDEN[lower])
    assert not bad


def test_importing_a_hazard_model_loads_no_engine():
    code = (
        "import sys; import rescue_des.hazards.fire; "
        "print(' '.join(sorted(m for m in sys.modules if m.startswith('rescue_des') or m in ('simpy', 'pydantic'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert "rescue_des.engine" not in out
    assert out == ["rescue_des", "rescue_des.hazards", "rescue_des.hazards.fire"]


def test_the_package_names_load_on_first_use():
    code = (
        "import sys, rescue_des; assert 'rescue_des.runner' not in sys.modules; "
        "from rescue_des import RunResult, Scenario, load_scenario, run; "
        "assert run.__module__ == 'rescue_des.runner' and 'rescue_des.engine' in sys.modules; "
        "print(rescue_des.__version__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip()
