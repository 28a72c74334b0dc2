"""The documentation's pictures and tables, made again from the current model.

    python bench/make_docs.py              # the pictures, the map table and the RL env table (a minute or two)
    python bench/make_docs.py --tables     # also every table whose command takes under 10 minutes (about 16 minutes)
    python bench/make_docs.py --landscape  # also the α landscape of the papers' map, table and picture (7-11 minutes)
    python bench/make_docs.py --only engine,env  # only these tables (docs/generated/NAME.md), no pictures

Maps come from the map search path (``rescue_des/city/mapsearch.py``: ``--map-dir DIR`` goes first,
then ``$RESCUE_DES_MAPS``, ``./maps``, the user's map folder, ...). A table or picture whose map
is not there is skipped, in one line, and its old file stays. Times are for 2 cores.

Tables are written to ``docs/generated/NAME.md``, which the pages include (``--8<--
"docs/generated/NAME.md"``, pymdownx.snippets): an italic line naming the command, the package
version, the machine's cores and the time it took, then what the command printed (its Markdown
as is, a plain-text table in a text block), with a folder of the map search path shown as
``MAPS``. Every file is written beside its place and renamed over it, so an interrupted remake
leaves each table and picture whole, old or new.

- always: ``maps.md`` (``rescue-des map info --json`` of the default city, ``kobe-legacy`` and
  ``test-gml``), ``env.md`` (``bench/bench_env.py --kobe --repeat 3``);
- ``--tables``: ``engine.md`` (``bench/bench_engine.py --repeat 2 --rounds 2 --big``),
  ``recording.md`` (``bench/bench_recording.py``), ``agent_shares.md`` (``bench/agent_shares.py
  --cities default,vc2006,20000 --repeat 2``), ``ablation.md`` (``bench/ablation.py``),
  ``reproduce_belbic.md`` and ``reproduce_prl.md`` (``rescue-des reproduce belbic|prl --jobs 2``);
- ``--landscape``: ``landscape_vc2006.md`` (``rescue-des landscape scenarios/vc2006.toml --seeds
  10 --jobs 2 --out out/landscape-vc2006``; a remake cut short goes on with ``--resume``).

Pictures (always, except the last):

- ``docs/virtual_city.png``: ``rescue-des map render --out docs/virtual_city.png`` (the embedded
  city, blockades of the earthquake at seed 1);
- ``docs/kobe.png``: ``rescue-des map render MAPS/kobe-legacy --out docs/kobe.png``;
- ``docs/score.png``: ``score.png`` of ``rescue-des analyze --plots`` on ``rescue-des run --seed 1``;
- ``docs/viewer.png``: that run's ``.rrd`` in Rerun's web viewer (``rescue-des view --web``), in
  headless Chromium (skipped, saying so, where Chromium or Selenium is missing);
- ``docs/landscape_vc2006.png`` (``--landscape``): ``landscape.png`` of the vc2006 landscape.

Tables that take longer name their command and version in their captions; run that command to
make one again.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
GENERATED = DOCS / "generated"
sys.path.insert(0, str(REPO))
MAPS_NOTE = "`MAPS`: the folder of the map search path that holds the map"


def cores() -> int:
    """The cores this process may run on (what the figures were measured with)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def find_map(name: str) -> Path | None:
    """The folder of map ``name`` on the map search path, or None."""
    from rescue_des.city.mapsearch import find_map_folder

    return find_map_folder(REPO / "scenarios", name)


def missing(names: tuple[str, ...]) -> list[str]:
    return [name for name in names if find_map(name) is None]


def write_atomic(path: Path, data: bytes) -> None:
    """``data`` into a temporary file beside ``path``, then renamed over it: whole or not at all."""
    from rescue_des.atomic import replace_atomic

    replace_atomic(path, lambda f: f.write(data))


def took(seconds: float) -> str:
    s = round(seconds)
    return f"{s} s" if s < 60 else f"{s // 60} min {s % 60} s" if s % 60 else f"{s // 60} min"


def version() -> str:
    """``rescue_des.__version__``, checked against the checkout's ``pyproject.toml``: a caption must
    not name another version than the code that ran."""
    import tomllib

    from rescue_des import __version__

    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    if __version__ != project:
        sys.exit(f"rescue_des.__version__ is {__version__}, pyproject.toml {project}: they must agree first")
    return __version__


class Load:
    """The machine's mean load average while a command runs, sampled every 10 s: a time taken on
    a machine busy with other work says so."""

    def __enter__(self) -> Load:
        self.samples: list[float] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.sample, daemon=True)
        self.thread.start()
        return self

    def sample(self) -> None:
        while True:
            self.samples.append(os.getloadavg()[0])
            if self.stop.wait(10):
                return

    def __exit__(self, *exc) -> None:
        self.stop.set()
        self.thread.join()

    def busy(self) -> str:
        """'' on a machine the command had to itself (mean load up to 1.5 per core)."""
        mean = sum(self.samples) / len(self.samples)
        return f" while the machine ran other work too (mean load {mean:.1f})" if mean > 1.5 * cores() else ""


def caption(shown: str, seconds: float | None, flag: str, note: str = "", busy: str = "") -> str:
    """The fragment's first line: command, version, machine, time, and how to make it again."""
    time_part = f", {took(seconds)}{busy}" if seconds is not None else ""
    note = f" ({note})" if note else ""
    return (
        f"*`{shown}`{note}, rescue_des {version()}, {cores()} cores{time_part}; "
        f"made by `python bench/make_docs.py{flag}`.*"
    )


def as_markdown(stdout: str) -> str:
    """What a command printed, for a page: Markdown as it is (its headings in bold, progress and
    'wrote' lines left out), anything else as a text block."""
    lines = [
        line.rstrip()
        for line in stdout.splitlines()
        if not re.match(r"\[\d+/\d+\] ", line) and not line.startswith("wrote ")
    ]
    text = re.sub(r"\n{3,}", "\n\n", "\n".join(lines)).strip("\n")
    if not any(line.startswith("| ") for line in lines):
        return f"```text\n{text}\n```"
    return re.sub(r"^#+ (.+)$", r"**\1**", text, flags=re.MULTILINE)  # no headings of its own in a page


def local_paths(text: str) -> str:
    """What a command printed, without this machine's folders: a folder of the map search path as
    ``MAPS``, a path in the checkout relative to it."""
    from rescue_des.city.mapsearch import search_dirs

    for folder in search_dirs():
        if folder.is_dir():
            text = text.replace(str(folder.resolve()), "MAPS")
    return text.replace(str(REPO) + os.sep, "")


def python(*args: str) -> str:
    """``python ARGS`` in the checkout, as a user runs it; its stdout (raises on a failure, with
    the last line of its stderr)."""
    proc = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=REPO)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        shown = "rescue-des " + " ".join(args[2:]) if args[:2] == ("-m", "rescue_des") else "python " + " ".join(args)
        raise RuntimeError(f"{shown} failed: {last}")
    return proc.stdout


def cli(*args: str) -> str:
    return python("-m", "rescue_des", *args)


@dataclass
class Table:
    """One fragment: ``docs/generated/{name}.md`` from what ``make()`` printed."""

    name: str
    shown: str  # the command as the caption names it
    maps: tuple[str, ...]  # map folders it needs
    make: Callable[[], str]  # runs the command; what it printed
    flag: str = ""  # the make_docs option that remakes it
    note: str = ""


def remake(table: Table) -> bool:
    """Run the table's command and write its fragment; False when it failed (the old one stays)."""
    out = GENERATED / f"{table.name}.md"
    gone = missing(table.maps)
    if gone:
        print(f"skipped {out.relative_to(REPO)}: {', '.join(gone)} not on the map search path")
        return True
    print(f"{out.relative_to(REPO)}: {table.shown} ...", flush=True)
    start = time.perf_counter()
    try:
        with Load() as load:
            printed = table.make()
    except RuntimeError as exc:
        print(f"failed {out.relative_to(REPO)}: {exc}")
        return False
    seconds = time.perf_counter() - start
    printed = local_paths(printed)
    note = table.note or (MAPS_NOTE if "MAPS/" in printed else "")
    text = caption(table.shown, seconds, table.flag, note, load.busy()) + "\n\n" + as_markdown(printed) + "\n"
    write_atomic(out, text.encode("utf-8"))
    print(f"wrote {out.relative_to(REPO)} ({took(seconds)})", flush=True)
    return True


def map_table() -> str:
    """The map table, from ``map info --json`` of each map."""
    maps = [
        ("default (generated)", None, "earthquake, seed 1"),
        ("Kobe (legacy)", find_map("kobe-legacy"), "`blockades.lst`"),
        ("test-gml", find_map("test-gml"), "earthquake, seed 1"),
    ]
    lines = [
        "| map | nodes | roads | paths | buildings | civilians | FB / PF / AT | refuges | fire points | impassable roads |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, folder, source in maps:
        i = json.loads(cli("map", "info", *([str(folder)] if folder else []), "--json"))
        lines.append(
            f"| {name} | {i['nodes']} | {i['roads']} | {i['paths']} | {i['buildings']} | {i['civilians']} | "
            f"{i['fire_brigades']} / {i['police_forces']} / {i['ambulance_teams']} | {i['refuges']} | "
            f"{i['fire_points']} | {i['blocked_roads']} ({source}) |"
        )
    return "\n".join(lines)


def landscape(flag: str) -> Table:
    """The vc2006 landscape; one that a remake of this version left unfinished goes on where it stopped."""
    current = version()
    folder = REPO / "out" / "landscape-vc2006"
    args = ["landscape", "scenarios/vc2006.toml", "--seeds", "10", "--jobs", "2"]
    stamp = folder / "make_docs_unfinished"  # there while a remake runs: its version
    resume = (folder / "runs.jsonl").exists() and stamp.exists() and stamp.read_text().strip() == current
    args += ["--out", str(folder.relative_to(REPO)), "--resume" if resume else "--force"]

    def make() -> str:
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(current + "\n")
        printed = cli(*args)
        write_atomic(DOCS / "landscape_vc2006.png", (folder / "landscape.png").read_bytes())
        stamp.unlink()
        print(f"wrote docs/landscape_vc2006.png; its runs are in {folder.relative_to(REPO)}")
        return printed

    note = "went on from the runs of an interrupted remake; the time is the rest's" if resume else ""
    return Table("landscape_vc2006", "rescue-des " + " ".join(args), ("vc-legacy",), make, flag, note)


def tables(flag: str) -> list[Table]:
    """The tables whose commands take under 10 minutes on 2 cores beyond the quick ones."""
    reproduce = ["reproduce", "--jobs", "2", "--force"]
    return [
        Table(
            "engine",
            "python bench/bench_engine.py --repeat 2 --rounds 2 --big",
            ("kobe-legacy", "vc-legacy"),
            lambda: python("bench/bench_engine.py", "--repeat", "2", "--rounds", "2", "--big"),
            flag,
        ),
        Table("recording", "python bench/bench_recording.py", (), lambda: python("bench/bench_recording.py"), flag),
        Table(
            "agent_shares",
            "python bench/agent_shares.py --cities default,vc2006,20000 --repeat 2",
            ("vc-legacy",),
            lambda: python("bench/agent_shares.py", "--cities", "default,vc2006,20000", "--repeat", "2"),
            flag,
        ),
        Table("ablation", "python bench/ablation.py", (), lambda: python("bench/ablation.py"), flag),
        Table(
            "reproduce_belbic",
            "rescue-des reproduce belbic --out out/belbic --jobs 2 --force",
            ("vc-legacy",),
            lambda: cli(*reproduce[:1], "belbic", "--out", "out/belbic", *reproduce[1:]),
            flag,
        ),
        Table(
            "reproduce_prl",
            "rescue-des reproduce prl --out out/prl --jobs 2 --force",
            ("vc-legacy",),
            lambda: cli(*reproduce[:1], "prl", "--out", "out/prl", *reproduce[1:]),
            flag,
        ),
    ]


def viewer_png(rrd: Path, out: Path) -> str:
    """The viewer on ``rrd`` in headless Chromium; '' when done, else why it was skipped."""
    from tests import browser

    if browser.MISSING:
        return browser.MISSING
    try:
        import selenium  # noqa: F401 - the dev extra
    except ImportError:
        return "selenium is not installed (pip install -e '.[dev]')"
    from rescue_des.record.rerun_sink import FIERYNESS_COLOURS

    ports = []
    for _ in range(2):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            ports.append(s.getsockname()[1])
    web = ["--web", "--port", str(ports[0]), "--grpc-port", str(ports[1])]
    server = subprocess.Popen(
        [sys.executable, "-m", "rescue_des", "view", str(rrd), *web],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        url = server.stdout.readline().split(" at ")[1].split()[0]
        ready = [0]

        def settled(png: bytes) -> bool:  # the map drawn, then two more frames for the plots to fill in
            if browser.share_of_colour(png, FIERYNESS_COLOURS[0], columns=slice(0, 800)) > 0.05:
                ready[0] += 1
            return ready[0] >= 3

        png, _ = browser.screenshot_when(url, settled, size=(1600, 1000), timeout=300)
        if not ready[0]:
            return "the web viewer showed no map within 300 s"
        write_atomic(out, png)
        return ""
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(timeout=30)


def pictures() -> None:
    """The map renders, the score curve and the viewer (``map render`` writes its PNG whole)."""
    print(cli("map", "render", "--out", "docs/virtual_city.png").strip())
    kobe = find_map("kobe-legacy")
    if kobe is not None:
        print(cli("map", "render", str(kobe), "--out", "docs/kobe.png").strip())
    else:
        print("skipped docs/kobe.png: kobe-legacy not on the map search path")
    with tempfile.TemporaryDirectory() as tmp:
        rrd, mcap = Path(tmp) / "run.rrd", Path(tmp) / "run.mcap"
        cli("run", "--seed", "1", "--rerun", str(rrd), "--mcap", str(mcap), "--json")
        cli("analyze", str(mcap), "--plots", tmp)
        write_atomic(DOCS / "score.png", (Path(tmp) / "score.png").read_bytes())
        print("docs/score.png")
        why = viewer_png(rrd, DOCS / "viewer.png")
        print(f"skipped docs/viewer.png: {why}" if why else "docs/viewer.png")


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], epilog="See the module docstring for what each option remakes."
    )
    parser.add_argument("--tables", action="store_true", help="also every table whose command takes under 10 min")
    parser.add_argument("--landscape", action="store_true", help="also the α landscape of the papers' map")
    parser.add_argument(
        "--only", metavar="NAMES", help="remake only these tables (comma-separated: maps,env,engine,...), no pictures"
    )
    parser.add_argument(
        "--map-dir", metavar="DIR", action="append", type=Path, default=[], help="put DIR first on the map search path"
    )
    args = parser.parse_args()
    from rescue_des.city.mapsearch import add_search_dirs

    for folder in args.map_dir:
        if not folder.is_dir():
            parser.error(f"--map-dir: {folder}: not a folder")
    add_search_dirs(folder.resolve() for folder in args.map_dir)  # the commands below inherit it
    os.chdir(REPO)  # the search path's relative folders, for this process and the commands alike
    version()  # before any run
    start = time.perf_counter()
    if args.only is None:
        try:
            pictures()
        except RuntimeError as exc:
            print(f"failed: {exc}")
            return 1
    todo = [
        Table(
            "maps",
            "rescue-des map info [MAPS/NAME] --json",
            ("kobe-legacy", "test-gml"),
            map_table,
            "",
            "one row each for the default city, kobe-legacy and test-gml; " + MAPS_NOTE,
        ),
        Table(
            "env",
            "python bench/bench_env.py --kobe --repeat 3",
            ("kobe-legacy",),
            lambda: python("bench/bench_env.py", "--kobe", "--repeat", "3"),
        ),
    ]
    if args.landscape or args.only:
        todo.append(landscape(" --landscape"))
    if args.tables or args.only:
        todo += tables(" --tables")
    if args.only:
        names = args.only.split(",")
        unknown = sorted(set(names) - {table.name for table in todo})
        if unknown:
            parser.error(f"--only: no table {', '.join(unknown)} (there are {', '.join(t.name for t in todo)})")
        todo = [table for table in todo if table.name in names]
    ok = [remake(table) for table in todo]
    print(f"done in {took(time.perf_counter() - start)}")
    return 0 if all(ok) else 1


if __name__ == "__main__":
    sys.exit(main())
