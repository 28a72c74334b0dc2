"""The README's images and its map, ablation, reproduction and speed tables from the current model.

The landscape figures the README quotes beside the image (the BELBIC setting's, the fresh-seed
re-runs, the bound rows) come from the ``rescue-des landscape`` commands it names.

    python bench/make_docs.py            # docs/*.png and the map table (about a minute)
    python bench/make_docs.py --tables   # also the ablation, reproduction and speed tables (about 20 minutes)
    python bench/make_docs.py --landscape  # also the landscape of the papers' map (about 11 minutes, 2 cores)

Images (each made here, as the README says under it):

- ``docs/virtual_city.png``: ``rescue-des map render --out docs/virtual_city.png`` (embedded city,
  blockades of the earthquake at seed 1);
- ``docs/kobe.png``: ``rescue-des map render ../shared/maps/kobe-legacy --out docs/kobe.png``;
- ``docs/score.png``: ``score.png`` of ``rescue-des analyze`` on ``rescue-des run`` (seed 1);
- ``docs/viewer.png``: that run's ``.rrd`` in Rerun's web viewer (``rescue-des view --web``), in
  headless Chromium (skipped, saying so, where Chromium or Selenium is missing);
- ``docs/landscape_vc2006.png`` (``--landscape``): ``landscape.png`` of ``rescue-des landscape
  scenarios/vc2006.toml --seeds 10 --jobs 2`` (skipped, saying so, without ``vc-legacy``).

Tables are printed as Markdown, to paste into the README: the map table always; with
``--tables`` the output of ``bench/ablation.py --kobe``, ``rescue-des reproduce belbic|prl`` and
``bench/bench_engine.py``, ``bench/bench_recording.py`` (their own tables).
"""

from __future__ import annotations

import argparse
import json
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
MAPS = REPO.parent / "shared" / "maps"
sys.path.insert(0, str(REPO))


def cli(*args: str) -> str:
    """``rescue-des ARGS`` as a user runs it; its stdout (stops the script on a failure)."""
    proc = subprocess.run([sys.executable, "-m", "rescue_des", *args], capture_output=True, text=True, cwd=REPO)
    if proc.returncode != 0:
        sys.exit(f"rescue-des {' '.join(args)} failed: {proc.stderr.strip()}")
    return proc.stdout


def map_table() -> str:
    """The README's map table, from ``map info`` of each map."""
    maps = [("default (generated)", None, "earthquake, seed 1")]
    if (MAPS / "kobe-legacy").exists():
        maps.append(("Kobe (legacy)", MAPS / "kobe-legacy", "`blockades.lst`"))
    if (MAPS / "test-gml").exists():
        maps.append(("test-gml", MAPS / "test-gml", "earthquake, seed 1"))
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
        out.write_bytes(png)
        return ""
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(timeout=30)


def landscape_png(out: Path) -> str:
    """The α landscape of the papers' full population on their map, the figure the README shows."""
    if not (MAPS / "vc-legacy").exists():
        return f"skipped {out.name}: {MAPS / 'vc-legacy'} not found"
    folder = REPO / "out" / "landscape-vc2006"
    args = ["landscape", "scenarios/vc2006.toml", "--seeds", "10", "--jobs", "2", "--out", str(folder)]
    print(cli(*args, "--resume" if (folder / "runs.jsonl").exists() else "--force").strip())
    shutil.copyfile(folder / "landscape.png", out)
    return str(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tables", action="store_true", help="also the ablation, reproduction and speed tables")
    parser.add_argument("--landscape", action="store_true", help="also the α landscape of the papers' map")
    args = parser.parse_args()
    DOCS.mkdir(exist_ok=True)
    print(cli("map", "render", "--out", str(DOCS / "virtual_city.png")).strip())
    if (MAPS / "kobe-legacy").exists():
        print(cli("map", "render", str(MAPS / "kobe-legacy"), "--out", str(DOCS / "kobe.png")).strip())
    else:
        print(f"skipped docs/kobe.png: {MAPS / 'kobe-legacy'} not found")
    with tempfile.TemporaryDirectory() as tmp:
        rrd, mcap = Path(tmp) / "run.rrd", Path(tmp) / "run.mcap"
        cli("run", "--seed", "1", "--rerun", str(rrd), "--mcap", str(mcap), "--json")
        cli("analyze", str(mcap), "--plots", tmp)
        shutil.copyfile(Path(tmp) / "score.png", DOCS / "score.png")
        print(DOCS / "score.png")
        why = viewer_png(rrd, DOCS / "viewer.png")
        print(f"skipped docs/viewer.png: {why}" if why else DOCS / "viewer.png")
    print("\nMaps (rescue-des map info):\n")
    print(map_table())
    if args.landscape:
        print(landscape_png(DOCS / "landscape_vc2006.png"))
    if args.tables:
        for title, cmd in (
            ("Ablation", [sys.executable, "bench/ablation.py", "--kobe"]),
            ("BELBIC", [sys.executable, "-m", "rescue_des", "reproduce", "belbic", "--out", "out/belbic", "--force"]),
            (
                "PRL",
                [sys.executable, "-m", "rescue_des", "reproduce", "prl", "--out", "out/prl", "--jobs", "2", "--force"],
            ),
            ("Speed", [sys.executable, "bench/bench_engine.py"]),
            ("Recording", [sys.executable, "bench/bench_recording.py"]),
        ):
            print(f"\n{title} ({' '.join(cmd[1:])}):\n", flush=True)
            subprocess.run(cmd, cwd=REPO, check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
