"""Shared fixtures: the sample maps (skipped with a reason where absent) and a tiny hand-made city.

The sample maps are the RoboCup Rescue server's Kobe, 2006 Virtual City and GML test map, found on
the map search path (``$RESCUE_DES_MAPS``, ``./maps``, the user's map folder, ``../shared/maps``).
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from rescue_des.city.mapsearch import search_dirs
from rescue_des.city.model import City, Population

REPO = Path(__file__).resolve().parents[1]
SAMPLE_NAMES = ("kobe-legacy", "vc-legacy", "test-gml")


def _sample_maps() -> Path:
    """The first folder of the map search path that holds a sample map (``maps`` when none does)."""
    for folder in search_dirs():
        if any((folder / name).is_dir() for name in SAMPLE_NAMES):
            return folder.resolve()
    return Path("maps").resolve()


SAMPLE_MAPS = _sample_maps()


@pytest.fixture(autouse=True)
def no_user_maps(tmp_path_factory, monkeypatch):
    """A developer's own fetched maps (the user's map folder) never change what a test runs on."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path_factory.mktemp("xdg")))


@pytest.fixture
def kobe_dir() -> Path:
    path = SAMPLE_MAPS / "kobe-legacy"
    if not (path / "node.bin").exists():
        pytest.skip(f"{path} not found (no sample maps on the map search path)")
    return path


@pytest.fixture
def gml_dir() -> Path:
    path = SAMPLE_MAPS / "test-gml"
    if not (path / "map.gml").exists():
        pytest.skip(f"{path} not found (no sample maps on the map search path)")
    return path


def square(cx: float, cy: float, half: float) -> np.ndarray:
    return np.array([[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half], [cx - half, cy + half]])


def make_tiny_city(with_blocks: bool = True) -> City:
    """A 3×3 grid of nodes 100 m apart (12 roads) with a bent dead end and four buildings."""
    xs, ys = np.meshgrid([0.0, 100.0, 200.0], [0.0, 100.0, 200.0])
    nodes = np.column_stack([xs.ravel(), ys.ravel()])
    nodes = np.vstack([nodes, [[300.0, 0.0], [350.0, 50.0]]])  # 9, 10: a dead-end lane with a bend
    head, tail = [], []
    for row in range(3):
        for col in range(3):
            k = 3 * row + col
            if col < 2:
                head.append(k), tail.append(k + 1)
            if row < 2:
                head.append(k), tail.append(k + 3)
    head += [2, 9]
    tail += [9, 10]
    head_a, tail_a = np.array(head), np.array(tail)
    length = np.linalg.norm(nodes[head_a] - nodes[tail_a], axis=1)
    width = np.full(len(head), 6.0)
    width[-2:] = 3.0
    bxy = np.array([[50.0, 50.0], [150.0, 50.0], [50.0, 150.0], [150.0, 150.0]])
    blocks = np.zeros(len(head))
    if with_blocks:
        blocks[0] = 6.0
        blocks[3] = 2.5
    return City(
        name="tiny",
        node_xy=nodes,
        road_head=head_a,
        road_tail=tail_a,
        road_length=length,
        road_width=width,
        building_xy=bxy,
        building_footprint=tuple(square(x, y, 20.0) for x, y in bxy),
        building_floors=np.array([1, 2, 3, 1]),
        building_material=np.array([0, 1, 2, 0]),
        building_entrance=np.array([0, 1, 3, 4]),
        refuges=np.array([3]),
        fire_stations=np.array([2]),
        population=Population(
            civilians=np.array([0, 0, 1]),
            fire_brigades=np.array([4]),
            police_forces=np.array([0, 8]),
            ambulance_teams=np.array([6]),
            fire_points=np.array([1]),
        ),
        initial_block_width=blocks if with_blocks else None,
    )


@pytest.fixture
def tiny_city() -> City:
    return make_tiny_city()


@dataclass
class CliResult:
    code: int
    out: str
    err: str


def run_cli(*args: str) -> CliResult:
    """``rescue-des ARGS`` in this process (``cli.main``, as the entry point calls it): no interpreter start."""
    from rescue_des.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return CliResult(code, out.getvalue(), err.getvalue())


@pytest.fixture
def cli(tmp_path, monkeypatch):
    """``run_cli`` in a fresh working folder (default outputs such as recordings/ land there)."""
    monkeypatch.chdir(tmp_path)
    return run_cli


def assert_one_line_error(result, *needles: str, code: int = 2) -> str:
    """Exit ``code``, one line on stderr naming every needle, no traceback; the line."""
    in_process = hasattr(result, "err")  # a CliResult, or a subprocess.CompletedProcess
    err = result.err if in_process else result.stderr
    rc = result.code if in_process else result.returncode
    assert rc == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def default_sigint() -> None:
    """For ``Popen(preexec_fn=...)``: the child hears Ctrl-C even where this process ignores it
    (a background job of a non-interactive shell, as some CI runners start us, inherits SIG_IGN)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
