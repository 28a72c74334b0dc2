"""Golden runs: a committed table of reference runs, so that any change to the model shows.

    python bench/golden.py          # run every row; print the table and what differs; exit 1 on a difference
    python bench/golden.py --write  # remake tests/golden_runs.json from the code now

A row is a scenario, a seed, a police, who responds and a number of cycles; the table holds what
that run gave: its event digest, score, decisions, coefficient updates and events.
``tests/test_golden_runs.py`` runs every row and compares every field. The rows cover the model
cheaply: the default city under each police and with nobody responding, the scripted aftershock,
the BELBIC paper's population, and the RoboCup Rescue sample maps (a legacy map, the GML test map,
the 2006 Virtual City) when they are on the map search path (``rescue-des maps fetch``,
``$RESCUE_DES_MAPS``); rows whose map is absent are skipped, saying so, and ``--write`` needs them all.

A change that changes a row on purpose is a model change: remake the table, bump the minor
version in ``pyproject.toml`` and add a CHANGELOG entry under "Model changes (digests change)"
(CONTRIBUTING.md, Tests).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "tests" / "golden_runs.json"
REMAKE = "python bench/golden.py --write"
MODEL_CHANGE = (
    f"If the change is meant, remake the table ({REMAKE}), bump the minor version in pyproject.toml "
    'and add a CHANGELOG entry under "Model changes (digests change)"'
)
SETTINGS = ("scenario", "seed", "police", "responders", "cycles")
OUTCOMES = ("digest", "score", "decisions", "coefficient_updates", "events")

if str(ROOT) not in sys.path:  # run as a script from anywhere: the package of this checkout
    sys.path.insert(0, str(ROOT))


@dataclass(frozen=True)
class Row:
    """One reference run. ``scenario`` is ``default`` (the embedded default city), a scenario file
    of this checkout, or ``map:NAME``, a map folder found on the map search path."""

    name: str
    scenario: str
    seed: int
    police: str
    cycles: int
    responders: str = "all"


ROWS = (
    Row("default-uniform", "default", 1, "uniform", 120),
    Row("default-uniform-seed-2", "default", 2, "uniform", 120),
    Row("default-expert", "default", 1, "expert", 120),
    Row("default-belbic", "default", 1, "belbic", 120),
    Row("default-prl", "default", 1, "prl", 120),
    Row("default-no-police", "default", 1, "none", 120),
    Row("default-nobody-responding", "default", 1, "uniform", 300, responders="none"),
    Row("aftershock", "scenarios/aftershock.toml", 3, "uniform", 210),  # every script action, the last at 200
    Row("belbic-vc", "scenarios/belbic_vc.toml", 1, "belbic", 120),
    Row("kobe-legacy", "map:kobe-legacy", 1, "uniform", 120),
    Row("test-gml", "map:test-gml", 1, "uniform", 300),
    Row("vc2006-prl", "scenarios/vc2006.toml", 1, "prl", 120),
)


def map_folder_needed(row: Row) -> str | None:
    """The map folder a row needs from the map search path, or None."""
    if row.scenario.startswith("map:"):
        return row.scenario.removeprefix("map:")
    if row.scenario == "scenarios/vc2006.toml":
        return "vc-legacy"
    return None


def missing_map(row: Row) -> str | None:
    """Why a row cannot run here (its map is not on the map search path), or None."""
    from rescue_des.city.mapsearch import find_map_folder

    name = map_folder_needed(row)
    if name is None or find_map_folder(".", name) is not None:
        return None
    return f"{name} not found on the map search path"


def scenario_of(row: Row):
    from rescue_des import load_scenario
    from rescue_des.city.mapsearch import find_map_folder
    from rescue_des.scenario import parse_scenario

    if row.scenario == "default":
        return load_scenario(None)
    if row.scenario.startswith("map:"):
        name = row.scenario.removeprefix("map:")
        folder = find_map_folder(".", name)
        kind = "gml" if (folder / "map.gml").exists() else "legacy"
        return parse_scenario({"name": name, "map": {"format": kind, "path": str(folder)}})
    return load_scenario(ROOT / row.scenario)


def run_row(row: Row) -> dict[str, Any]:
    """The row's settings and what its run gives now (no recording)."""
    from rescue_des import run

    result = run(scenario_of(row), seed=row.seed, cycles=row.cycles, police=row.police, responders=row.responders)
    return {"name": row.name, **{k: v for k, v in asdict(row).items() if k in SETTINGS}} | {
        key: getattr(result, key) for key in OUTCOMES
    }


def read_table(path: Path = TABLE) -> dict[str, dict[str, Any]]:
    """The committed rows by name (empty when there is no table yet)."""
    if not path.exists():
        return {}
    return {row["name"]: row for row in json.loads(path.read_text(encoding="utf-8"))["rows"]}


def differences(recorded: dict[str, Any] | None, now: dict[str, Any]) -> list[str]:
    """What differs between a committed row and the run of now, one phrase per field."""
    if recorded is None:
        return ["not in the table"]
    return [
        f"{key} {recorded.get(key)!r} -> {now[key]!r}"
        for key in (*SETTINGS, *OUTCOMES)
        if recorded.get(key) != now[key]
    ]


def failure_message(changed: dict[str, list[str]]) -> str:
    rows = "; ".join(f"{name}: {', '.join(diff)}" for name, diff in changed.items())
    return f"golden runs changed ({TABLE.relative_to(ROOT)}): {rows}. {MODEL_CHANGE}."


def write_table(rows: list[dict[str, Any]], path: Path = TABLE) -> None:
    from rescue_des import __version__

    about = f"Reference runs of bench/golden.py; remade by {REMAKE} (CONTRIBUTING.md, Tests)."
    lines = ",\n".join(f"  {json.dumps(row)}" for row in rows)  # a row a line: a remake's diff names its rows
    text = (
        f'{{\n "about": {json.dumps(about)},\n "made_with": "rescue_des {__version__}",\n "rows": [\n{lines}\n ]\n}}\n'
    )
    path.write_text(text, encoding="utf-8")


def print_table(rows: list[dict[str, Any]], seconds: dict[str, float]) -> None:
    head = f"{'row':27} {'police':8} {'seed':>4} {'cycles':>6} {'digest':12} {'score':>9} {'decisions':>9} {'updates':>7} {'events':>6} {'s':>5}"
    print(head)
    for r in rows:
        print(
            f"{r['name']:27} {r['police'] if r['responders'] == 'all' else 'nobody':8} {r['seed']:>4} {r['cycles']:>6} "
            f"{r['digest'][:12]:12} {r['score']:>9.4f} {r['decisions']:>9} {r['coefficient_updates']:>7} "
            f"{r['events']:>6} {seconds[r['name']]:>5.2f}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"remake {TABLE.relative_to(ROOT)} from the code now")
    args = ap.parse_args(argv)
    absent = {row.name: why for row in ROWS if (why := missing_map(row))}
    if args.write and absent:
        why = "; ".join(f"{k}: {v}" for k, v in absent.items())
        print(
            f"--write needs every row, so the sample maps on the map search path (CONTRIBUTING.md, Tests); {why}",
            file=sys.stderr,
        )
        return 2
    recorded = read_table()
    rows, seconds, changed = [], {}, {}
    for row in ROWS:
        if row.name in absent:
            continue
        start = time.perf_counter()
        now = run_row(row)
        seconds[row.name] = time.perf_counter() - start
        rows.append(now)
        if diff := differences(recorded.get(row.name), now):
            changed[row.name] = diff
    print_table(rows, seconds)
    for name, why in absent.items():
        print(f"skipped {name}: {why}")
    if args.write:
        write_table(rows)
        print(f"wrote {TABLE.relative_to(ROOT)} ({len(rows)} rows)")
        return 0
    stale = sorted(set(recorded) - {row.name for row in ROWS})
    for name in stale:
        changed[name] = ["in the table but no longer a row"]
    for name, diff in changed.items():
        print(f"changed {name}: {', '.join(diff)}")
    if changed:
        print(MODEL_CHANGE + ".")
        return 1
    print(f"all {len(rows)} rows as in {TABLE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
