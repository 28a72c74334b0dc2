"""Mutated inputs for the fuzz tests (``tests/test_fuzz.py``) and the long run (``bench/fuzz.py``).

Each *kind* starts from a valid input, mutates it with a ``random.Random`` (so hypothesis can
drive it and a seed can replay it), writes the case to a folder and loads it as the command line
would. ``outcome`` runs a case under a time bound and names what happened:

- ``ok``: loaded (a mutation may leave a valid input);
- ``error``: one ``RescueDesError`` line, as the CLI prints it (exit 2);
- ``traceback``: any other exception, or an error message of more than one line;
- ``hang``: past the time bound.

Two kinds run the command line itself (``Kind.process``): on a disk of a drawn size (a tmpfs as
root, else a file-size limit) and under SIGINT or SIGTERM at a drawn moment; their "input" is
the drawn settings, and their outcome is read from the exit code and stderr.
"""

from __future__ import annotations

import json
import random
import re
import shutil
import signal
import struct
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rescue_des.errors import RescueDesError

REPO = Path(__file__).resolve().parents[1]
TIME_BOUND_S = 20.0
PROCESS_TIME_BOUND_S = 180.0  # a case of a kind that starts the command line (``Kind.process``)

# ---- mutations ------------------------------------------------------------------------------------

INTERESTING_INTS = (0, 1, -1, 2, 255, 65535, 2**31 - 1, -(2**31), 2**31, 2**32 - 1, 10**6)
TOML_VALUES = (
    "0",
    "-1",
    "1",
    "1.5",
    "-0.0",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "9223372036854775807",
    "9223372036854775808",
    "100000000",
    '"text"',
    '""',
    '"../../nowhere"',
    "true",
    "false",
    "[]",
    "[1, 2, 3]",
    '["a"]',
    "{}",
    "{ a = 1 }",
    "1979-05-27",
)
JSON_VALUES = (None, 0, -1, 1.5, 1e308, -1e308, 2**63, "", "x", True, False, [], {}, [1] * 9, {"a": 1})


def truncate(rng: random.Random, data: bytes) -> bytes:
    return data[: rng.randrange(len(data) + 1)]


def flip_bits(rng: random.Random, data: bytes) -> bytes:
    if not data:
        return data
    out = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        pos = rng.randrange(len(out))
        out[pos] ^= 1 << rng.randrange(8)
    return bytes(out)


def overwrite_int32(rng: random.Random, data: bytes) -> bytes:
    """A count, id or coordinate (the legacy files are int32 words) set to an interesting value."""
    if len(data) < 4:
        return data
    out = bytearray(data)
    words = len(out) // 4
    pos = 4 * (0 if rng.random() < 0.3 else rng.randrange(words))  # the first word is the record count
    value = rng.choice(INTERESTING_INTS) if rng.random() < 0.8 else rng.randint(-(2**31), 2**31 - 1)
    out[pos : pos + 4] = struct.pack("<I", value & 0xFFFFFFFF)
    return bytes(out)


def splice(rng: random.Random, data: bytes) -> bytes:
    """Insert, delete or duplicate a run of bytes."""
    if not data:
        return bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
    a = rng.randrange(len(data))
    b = min(len(data), a + rng.randint(1, 64))
    choice = rng.randrange(3)
    if choice == 0:
        return data[:a] + bytes(rng.randrange(256) for _ in range(rng.randint(1, 16))) + data[a:]
    if choice == 1:
        return data[:a] + data[b:]
    return data[:b] + data[a:b] + data[b:]


def mutate_lines(rng: random.Random, data: bytes) -> bytes:
    """Delete, duplicate, swap or cut lines of a text file."""
    lines = data.split(b"\n")
    if len(lines) < 2:
        return splice(rng, data)
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    choice = rng.randrange(4)
    if choice == 0:
        del lines[i]
    elif choice == 1:
        lines.insert(i, lines[j])
    elif choice == 2:
        lines[i], lines[j] = lines[j], lines[i]
    else:
        lines[i] = lines[i][: rng.randrange(len(lines[i]) + 1)]
    return b"\n".join(lines)


NUMBER = re.compile(rb"-?\d+(\.\d+)?(e-?\d+)?")


def mutate_numbers(rng: random.Random, data: bytes) -> bytes:
    """One number of a text file replaced by another number or by junk."""
    found = list(NUMBER.finditer(data))
    if not found:
        return splice(rng, data)
    m = rng.choice(found)
    new = rng.choice([b"0", b"-1", b"1e309", b"nan", b"99999999999999999999", b"x", b"", b"-0", b"3.5", b"2147483648"])
    return data[: m.start()] + new + data[m.end() :]


def mutate_toml(rng: random.Random, data: bytes) -> bytes:
    """Keys, types and values of a TOML file: a value replaced, a key renamed, dropped or repeated."""
    lines = data.decode("utf-8", errors="replace").split("\n")
    assignments = [k for k, line in enumerate(lines) if re.match(r"^\s*[A-Za-z_]+\s*=", line)]
    if not assignments:
        return splice(rng, data)
    k = rng.choice(assignments)
    key, _, _ = lines[k].partition("=")
    choice = rng.randrange(5)
    if choice <= 1:
        lines[k] = f"{key}= {rng.choice(TOML_VALUES)}"
    elif choice == 2:
        lines[k] = lines[k].replace(key.strip(), key.strip() + rng.choice(["s", "_", "x"]), 1)  # a typo
    elif choice == 3:
        del lines[k]
    else:
        lines.insert(k, lines[k])  # a key given twice
    return "\n".join(lines).encode("utf-8")


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _paths(value, (*prefix, i))


def mutate_json(rng: random.Random, data: bytes) -> bytes:
    """A JSON document with one value replaced (by another type, size or sign), or a key dropped."""
    try:
        doc = json.loads(data)
    except ValueError:
        return splice(rng, data)
    path = rng.choice(list(_paths(doc)))
    if not path:
        return json.dumps(rng.choice(JSON_VALUES)).encode()
    parent = doc
    for part in path[:-1]:
        parent = parent[part]
    if isinstance(parent, dict) and rng.random() < 0.3:
        del parent[path[-1]]
    else:
        parent[path[-1]] = rng.choice(JSON_VALUES)
    text = json.dumps(doc)
    if rng.random() < 0.1:
        text = text.replace("1.5", "NaN", 1)  # Python's json reads NaN
    return text.encode()


Mutator = Callable[[random.Random, bytes], bytes]
BINARY: tuple[Mutator, ...] = (truncate, flip_bits, overwrite_int32, overwrite_int32, splice)
TEXT: tuple[Mutator, ...] = (truncate, flip_bits, splice, mutate_lines, mutate_numbers, mutate_numbers)


def mutate(rng: random.Random, data: bytes, mutators: tuple[Mutator, ...]) -> bytes:
    """One to three mutations in a row."""
    for _ in range(rng.choice((1, 1, 1, 2, 3))):
        data = rng.choice(mutators)(rng, data)
    return data


# ---- the inputs ----------------------------------------------------------------------------------


def _tiny_legacy(folder: Path) -> Path:
    from rescue_des.city.legacy_writer import write_legacy
    from tests.conftest import make_tiny_city

    write_legacy(make_tiny_city(), folder)
    return folder


def _tiny_gml(folder: Path) -> Path:
    from tests.test_gml import TINY_AREAS, TINY_NODES, TINY_SCENARIO, make_gml, write_map

    return write_map(folder, make_gml(TINY_NODES, TINY_AREAS), TINY_SCENARIO)


def _tiny_mcap(folder: Path) -> Path:
    from rescue_des.city.prepared import prepare_city
    from rescue_des.record.mcap_sink import McapSink
    from tests.conftest import make_tiny_city
    from tests.synthetic import human_kinds, synthetic_events, synthetic_meta

    prepared = prepare_city(make_tiny_city(), free_police=1, seed=0)
    kind = human_kinds(prepared)
    path = folder / "r.mcap"
    sink = McapSink(path, chunk_size=4096, flush_cycles=2)
    sink.start(synthetic_meta("tiny", 3, 12), prepared, kind, np.flatnonzero(kind == 2))
    for e in synthetic_events(prepared, cycles=12, seed=3, decide_every=3):
        sink(e)
    sink.close(True)
    return path


def _map_info(folder: Path) -> None:
    """What ``rescue-des map info FOLDER`` does."""
    from rescue_des.city.summary import map_info
    from rescue_des.cli import _prepared_from

    scenario, prepared, blocks = _prepared_from(folder)
    json.dumps(map_info(prepared, blocks, scenario.disaster.passage_width))


def _scenario(path: Path) -> None:
    """What ``scenario check`` does, and two cycles of a run when the map is small (not generated)."""
    from rescue_des.city.load import load_city
    from rescue_des.engine import Simulation
    from rescue_des.scenario import load_scenario

    scenario = load_scenario(path)
    if scenario.map.format != "generated":
        load_city(scenario)
        Simulation(scenario, cycles=2).run()


def _store(path: Path) -> None:
    from rescue_des.police.coefficients import check_method, load_coefficients

    store = load_coefficients(path)
    check_method(store, store["method"], path)


def _recording(path: Path) -> None:
    from rescue_des import analysis

    json.dumps(analysis.summarize(analysis.load(path)), allow_nan=False)


@dataclass(frozen=True)
class Kind:
    """One kind of input: the files of a valid one, the file a case mutates, how, and its loader."""

    name: str
    base: Callable[[Path], Path]  # writes a valid input into a folder; returns what the loader takes
    target: str  # the file mutated, relative to the folder
    mutators: tuple[Mutator, ...]
    load: Callable[[Path], None]
    process: bool = False  # a case starts the command line (seconds each, not milliseconds)


# ---- the command line under a disk that fills, and under a signal --------------------------------
#
# A case of these kinds is a JSON file of drawn settings (the "mutation" draws them); the loader
# runs ``python -m rescue_des`` with them and says what came of it: success, one line and the exit
# code that goes with it (an ``error``), or anything else (a ``traceback``).


class Disk:
    """A folder that holds only ``kib`` KiB: a tmpfs where this process may mount one (as root,
    in CI), else the folder as it is and a file-size limit for the processes that write in it
    (RLIMIT_FSIZE: a write past it fails with EFBIG, Python ignoring SIGXFSZ)."""

    _can_mount: bool | None = None

    def __init__(self, folder: Path, kib: int) -> None:
        self.folder, self.kib = folder, kib
        self.mounted = False

    @classmethod
    def can_mount(cls) -> bool:
        if cls._can_mount is None:
            import os
            import tempfile

            cls._can_mount = False
            if hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("mount"):
                with tempfile.TemporaryDirectory() as tmp:
                    if _mount(Path(tmp), 64):
                        cls._can_mount = _umount(Path(tmp))
        return cls._can_mount

    def __enter__(self) -> Disk:
        self.folder.mkdir(parents=True, exist_ok=True)
        self.mounted = self.can_mount() and _mount(self.folder, self.kib)
        return self

    def __exit__(self, *exc) -> None:
        if self.mounted:
            _umount(self.folder)

    def preexec(self) -> Callable[[], None] | None:
        if self.mounted:
            return None
        import resource

        limit = self.kib * 1024
        return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def _mount(folder: Path, kib: int) -> bool:
    import subprocess

    cmd = ["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(folder)]
    return subprocess.run(cmd, capture_output=True).returncode == 0


def _umount(folder: Path) -> bool:
    import subprocess

    return subprocess.run(["umount", "-l", str(folder)], capture_output=True).returncode == 0


def cli_process(args: list[str], cwd: Path, preexec: Callable[[], None] | None = None):
    """``python -m rescue_des ARGS`` started in ``cwd`` (Ctrl-C heard even where we ignore it)."""
    import subprocess
    import sys

    from tests.conftest import default_sigint

    def before() -> None:
        default_sigint()
        if preexec is not None:
            preexec()

    return subprocess.Popen(
        [sys.executable, "-m", "rescue_des", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=before,
    )


def finish(proc, timeout: float = 120.0) -> tuple[int, str, str]:
    """The exit code and output of ``proc``; killed if it is not done in time (or a Hang comes)."""
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


def one_line(code: int, err: str, expected: tuple[int, ...], what: str) -> str:
    """The one line on stderr of a process that ended with one of ``expected``; AssertionError otherwise."""
    lines = err.strip().splitlines()
    assert code in expected, f"{what}: exit {code}, expected one of {expected}: {err}"
    assert len(lines) == 1 and "Traceback" not in err, f"{what}: not one line: {err}"
    return lines[0]


def mcap_reads(path: Path, closed: bool) -> None:
    from rescue_des import analysis

    rec = analysis.load(path)  # a partial file reads up to where it ends
    assert not closed or rec.end is not None, f"{path}: no end record"


def rrd_verifies(path: Path) -> None:
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, f"{path}: rerun rrd verify: {done.stdout}{done.stderr}"


def rrd_reads(path: Path) -> None:
    """Every chunk up to where the file ends reads back (no footer after a failed write)."""
    import warnings

    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "RRD file has no footer"
        for chunk in RrdReader(path).stream():
            chunk.to_record_batch()


DISK_COMMANDS = {
    "run": ["run", "--rerun", "{d}/a.rrd", "--mcap", "{d}/a.mcap", "--json"],
    "run-rrd": ["run", "--rerun", "{d}/a.rrd", "--json"],
    "run-mcap": ["run", "--mcap", "{d}/a.mcap", "--json"],
    "learn": ["learn", "--method", "prl", "--runs", "2", "--record", "all", "--out", "{d}/l"],
}


def _draw_disk(rng: random.Random, data: bytes) -> bytes:
    case = {
        "command": rng.choice(sorted(DISK_COMMANDS)),
        "kib": round(8 * 2 ** rng.uniform(0, 8)),  # 8 KiB to 2 MiB: fails at the start, midway, at the end, or not
        "cycles": rng.choice((5, 20, 60, 150)),
    }
    return json.dumps(case).encode()


def disk_full(path: Path) -> None:
    """A command writing to a disk of a drawn size: it finishes, or says in one line which file it
    could not write (exit 2); a run's recordings read back up to where they end."""
    case = json.loads(path.read_text())
    with Disk(path.parent / "disk", case["kib"]) as disk:
        d = str(disk.folder)
        args = [a.format(d=d) for a in DISK_COMMANDS[case["command"]]] + ["--cycles", str(case["cycles"])]
        code, _, err = finish(cli_process(args, path.parent, disk.preexec()))
        what = f"{case} on {'a tmpfs' if disk.mounted else 'a file-size limit'}"
        if code == 0 and not err.strip():
            return
        line = one_line(code, err, (2,), what)
        assert "cannot" in line and d in line, f"{what}: {line}"
        if case["command"].startswith("run"):
            for name, reads in (("a.mcap", lambda p: mcap_reads(p, closed=False)), ("a.rrd", rrd_reads)):
                if (disk.folder / name).exists() and name not in line and (disk.folder / name).stat().st_size:
                    reads(disk.folder / name)
        raise RescueDesError(line.removeprefix("error: "))


#: rescue_des's own files: a traceback through one of them is ours
PACKAGE = str(Path(__import__("rescue_des").__file__).resolve().parent) + "/"
SIGNAL_COMMANDS = {
    "run": ["run", "--cycles", "100000", "--rerun", "r.rrd", "--mcap", "r.mcap", "--json"],
    "run-short": ["run", "--cycles", "40", "--rerun", "r.rrd", "--mcap", "r.mcap", "--json"],
    "learn": ["learn", "--method", "prl", "--runs", "3", "--cycles", "40", "--record", "all", "--out", "c"],
}


def _draw_signal(rng: random.Random, data: bytes) -> bytes:
    case = {
        "command": rng.choice(sorted(SIGNAL_COMMANDS)),
        "signal": rng.choice(("SIGINT", "SIGTERM")),
        "delay": round(rng.uniform(0.0, 4.0), 3),
    }
    return json.dumps(case).encode()


def stopped(path: Path) -> None:
    """A command given SIGINT or SIGTERM after a drawn delay: it finished first, or it says in one
    line how far it went (exit 130 or 143), or it was still starting Python (killed by the signal,
    silent); whatever recording it names is closed: ``rerun rrd verify`` passes, the MCAP has its end."""
    import time

    case = json.loads(path.read_text())
    signum = getattr(signal, case["signal"])
    folder = path.parent
    proc = cli_process(SIGNAL_COMMANDS[case["command"]], folder)
    time.sleep(case["delay"])
    proc.send_signal(signum)
    code, _, err = finish(proc)
    what = str(case)
    if "Traceback" in err and PACKAGE not in err:
        return  # the interpreter's own first milliseconds (site, .pth files), before any of our files ran
    if code == -signum and not err.strip():  # before the signal was taken: nothing started, nothing said
        return
    line = "" if code == 0 and not err.strip() else one_line(code, err, (128 + signum, -signum), what)
    for rrd in sorted(folder.rglob("*.rrd")):
        rrd_verifies(rrd)
    for mcap in sorted(folder.rglob("*.mcap")):
        mcap_reads(mcap, closed=True)
    if line:
        assert line.startswith(("interrupted", "terminated (SIGTERM)")), f"{what}: {line}"
        raise RescueDesError(line)  # one line saying how far it went


def _case_file(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "case.json").write_text("{}")
    return folder / "case.json"


def _scenario_base(text: str) -> Callable[[Path], Path]:
    def base(folder: Path) -> Path:
        _tiny_legacy(folder / "legacy")
        (folder / "s.toml").write_text(text, encoding="utf-8")
        return folder / "s.toml"

    return base


LEGACY_TOML = """name = "fuzz"
[map]
format = "legacy"
path = "legacy"
[run]
seed = 2
cycles = 20
[police]
coefficients = "prl"
[[script]]
cycle = 1
action = "ignite"
buildings = [0]
[[script]]
cycle = 2
action = "set"
key = "police.clear_rate"
value = 5.0
"""

STORE = {
    "format": "rescue_des.coefficients",
    "version": 1,
    "method": "belbic",
    "feature_names": None,  # filled in below
    "police": {"0": {"method": "belbic", "alpha": [1.0, 1.5, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0]}},
    "run": {"run": 1, "seed": 3, "score": 50.0},
}


def _store_base(folder: Path) -> Path:
    from rescue_des.police.features import FEATURE_NAMES

    store = json.loads(json.dumps(STORE))
    store["feature_names"] = list(FEATURE_NAMES)
    store["police"]["0"]["G_a"] = [[0.1, 0.2, 0.3]] * len(FEATURE_NAMES)
    path = folder / "alpha.json"
    path.write_text(json.dumps(store, indent=2))
    return path


def _folder_of(make: Callable[[Path], Path]) -> Callable[[Path], Path]:
    def base(folder: Path) -> Path:
        return make(folder / "map")

    return base


KINDS: dict[str, Kind] = {
    k.name: k
    for k in (
        Kind("scenario.toml", _scenario_base(LEGACY_TOML), "s.toml", (*TEXT, mutate_toml, mutate_toml), _scenario),
        Kind(
            "scenario.toml (default)",
            _scenario_base((REPO / "scenarios" / "aftershock.toml").read_text()),
            "s.toml",
            (truncate, mutate_toml, mutate_toml, mutate_lines),
            _scenario,
        ),
        Kind("node.bin", _folder_of(_tiny_legacy), "map/node.bin", BINARY, _map_info),
        Kind("road.bin", _folder_of(_tiny_legacy), "map/road.bin", BINARY, _map_info),
        Kind("building.bin", _folder_of(_tiny_legacy), "map/building.bin", BINARY, _map_info),
        Kind("gisini.txt", _folder_of(_tiny_legacy), "map/gisini.txt", TEXT, _map_info),
        Kind("blockades.lst", _folder_of(_tiny_legacy), "map/blockades.lst", TEXT, _map_info),
        Kind("map.gml", _folder_of(_tiny_gml), "map/map.gml", TEXT, _map_info),
        Kind("scenario.xml", _folder_of(_tiny_gml), "map/scenario.xml", TEXT, _map_info),
        Kind("coefficients.json", _store_base, "alpha.json", (*TEXT, mutate_json, mutate_json, mutate_json), _store),
        Kind("recording.mcap", _tiny_mcap, "r.mcap", (truncate, truncate, flip_bits, splice), _recording),
        Kind("disk full", _case_file, "case.json", (_draw_disk,), disk_full, process=True),
        Kind("signal", _case_file, "case.json", (_draw_signal,), stopped, process=True),
    )
}


class Hang(BaseException):
    """The time bound of a case ran out (a BaseException, so no ``except Exception`` swallows it)."""


def _alarm(signum, frame):
    raise Hang


def outcome(load: Callable[[Path], None], path: Path, time_bound: float = TIME_BOUND_S) -> tuple[str, str]:
    """(ok | error | traceback | hang, detail) for one case, under ``time_bound`` seconds."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, time_bound)
    try:
        load(path)
        return "ok", ""
    except Hang:
        return "hang", f"more than {time_bound:g} s"
    except RescueDesError as exc:
        text = f"error: {exc}"
        return ("error", text) if "\n" not in text and str(exc).strip() else ("traceback", f"not one line: {text!r}")
    except Exception:
        return "traceback", traceback.format_exc()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


class Bases:
    """The valid inputs, written once per kind; a case copies its kind's folder and mutates one file."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.made: dict[str, Path] = {}

    def case(self, kind: Kind, rng: random.Random, folder: Path) -> Path:
        """``folder`` holding one mutated case of ``kind``; returns what the loader takes."""
        src = self.root / re.sub(r"\W+", "_", kind.name)
        if kind.name not in self.made:
            src.mkdir(parents=True, exist_ok=True)
            self.made[kind.name] = kind.base(src).relative_to(src)
        if folder.exists():
            shutil.rmtree(folder)
        shutil.copytree(src, folder)
        target = folder / kind.target
        target.write_bytes(mutate(rng, target.read_bytes(), kind.mutators))
        return folder / self.made[kind.name]
