"""The ``rescue-des`` command: argument handling only; the work lives in the modules it calls.

Every mistake, on the command line or in a file, and every write that fails (a full disk),
becomes one line on stderr and exit code 2 (``RescueDesError``, what typer raises for usage
errors, an ``OSError``); Ctrl-C becomes one line saying what was kept and exit code 130
(``Interrupted``), SIGTERM the same with 143, from the first import on; a closed stdout
(``| head``) ends quietly with 141. Never a traceback for any of them.
"""

from __future__ import annotations

import sys

try:  # Ctrl-C (or SIGTERM, where taken as Ctrl-C) while the command loads: one line, never a traceback
    import json
    from collections.abc import Sequence
    from dataclasses import replace
    from pathlib import Path
    from typing import Annotated

    import typer

    import rescue_des
    from rescue_des.city.load import scenario_at
    from rescue_des.errors import STOPS, Interrupted, RescueDesError, Terminated, UsageError
    from rescue_des.scenario import MAX_CYCLES, MAX_SEED
except BaseException as _stop:
    _term = type(_stop).__name__ == "Terminated"
    if not (_term or isinstance(_stop, KeyboardInterrupt)):
        raise
    print(f"{'terminated (SIGTERM)' if _term else 'interrupted'} while starting; nothing was done", file=sys.stderr)
    raise SystemExit(143 if _term else 130) from None

#: bounds of the counts that only the command line gives (cycles and seeds share the scenario's)
MAX_RUNS = 10_000
MAX_JOBS = 256
MAX_GAMMA = 10.0

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,  # plain help: no '<bool>' beside flags, fine in any terminal or log
    help="Earthquake response simulator with learning police.",
)
map_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="Inspect and draw city maps.")
scenario_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="Scenario files: schema and validation.")
maps_app = typer.Typer(
    no_args_is_help=True, rich_markup_mode=None, help="The RoboCup Rescue server's maps: list, fetch (SHA-256 checked)."
)
app.add_typer(map_app, name="map")
app.add_typer(scenario_app, name="scenario")
app.add_typer(maps_app, name="maps")


def _whole(value: str | int) -> int:
    """A count as the command line takes it: digits only, as in a scenario file (``--seed 1.0``
    is refused there too, and by the Python API)."""
    if isinstance(value, int):
        return value  # a default
    text = value.strip()
    if not text.lstrip("-").isdigit():
        raise typer.BadParameter(f"expected a whole number (an integer such as 3), got {value!r}")
    return int(text)


Scenario_ = Annotated[
    Path | None,
    typer.Argument(
        metavar="SCENARIO",
        help="Scenario .toml, map folder, or a shipped scenario's name (rescue-des scenario list; default: the embedded Virtual City)",
    ),
]
Cycles = Annotated[
    int | None,
    typer.Option(metavar="N", parser=_whole, help=f"Cycles per run, 1-{MAX_CYCLES:,} (default: the scenario's)."),
]
MAP_DIR_HELP = (
    "A folder that holds map folders, searched for a scenario's [map] path (repeatable; also $RESCUE_DES_MAPS)."
)


def _add_map_dirs(folders: list[Path] | None) -> list[Path] | None:
    """--map-dir, before the command or after it: the folders go first on the map search path."""
    from rescue_des.city.mapsearch import add_search_dirs

    for folder in folders or []:
        if not folder.is_dir():
            raise UsageError(f"--map-dir: {folder}: not a folder")
    add_search_dirs(folders or [])
    return folders


MapDirs = Annotated[
    list[Path] | None, typer.Option("--map-dir", metavar="DIR", callback=_add_map_dirs, help=MAP_DIR_HELP)
]


def _version(value: bool) -> None:
    if value:
        print(f"rescue-des {rescue_des.__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
    map_dir: Annotated[
        list[Path] | None,
        typer.Option(
            "--map-dir",
            metavar="DIR",
            help="A folder that holds map folders, searched for a scenario's [map] path (repeatable; also $RESCUE_DES_MAPS).",
        ),
    ] = None,
) -> None:
    """Earthquake response simulator with learning police."""
    _add_map_dirs(map_dir)


def _bounded(option: str, value: int | None, low: int, high: int) -> None:
    """A count given on the command line lies in [low, high], else one line naming the option."""
    if value is not None and not low <= value <= high:
        raise UsageError(f"{option}: expected a whole number from {low} to {high:,}, got {value}")


def _choice(option: str, value: str | None, choices: Sequence[str]) -> None:
    if value is not None and value not in choices:
        raise UsageError(f"{option}: expected {', '.join(choices[:-1])} or {choices[-1]}, got {value!r}")


def _methods(which: str) -> str:
    """The registry's built-in police methods of a list, for an option's help."""
    from rescue_des.police import registry

    return " | ".join(getattr(registry, which)())


def _police_method(option: str, value: str | None, which: str, scenario=None) -> None:
    """A police method of the registry (``which``: its list of built-ins) or a plug-in that loads;
    with ``scenario``, the scenario's own (its error names the file)."""
    if value is not None:
        from rescue_des.errors import ScenarioError
        from rescue_des.police import registry

        error, path = (UsageError, None) if scenario is None else (ScenarioError, scenario.source)
        registry.check_method(value, option, getattr(registry, which)(), error=error, path=path, cli=True)


def _file_label(method: str) -> str:
    from rescue_des.police.registry import file_label

    return file_label(method)


def _prepared_from(target: Path | None):
    """A scenario file, a map folder, or None (the embedded default) → (scenario, prepared city, blocks)."""
    from rescue_des.city.load import load_city
    from rescue_des.city.prepared import prepare_city

    scenario = scenario_at(target)
    city = load_city(scenario)
    prepared = prepare_city(city, scenario.police.free_police, seed=scenario.map.generate.seed)
    blocks = city.initial_block_width
    if blocks is None:
        # no blockades file: show what the scenario's earthquake leaves at cycle 1 (run seed)
        from rescue_des.engine import Simulation

        sim = Simulation(scenario, cycles=1, responders="none", prepared=prepared)
        sim.run()
        blocks = sim.world.roads.block.copy()
    return scenario, prepared, blocks


def _progress_bar(total: int, enabled: bool):
    """A rich progress bar on a terminal (stderr), nothing otherwise; returns (callback, stop)."""
    if not enabled or not sys.stderr.isatty():
        return None, lambda: None
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(
        TextColumn("cycle {task.completed}/{task.total}"),
        BarColumn(),
        TimeElapsedColumn(),
        transient=True,
        console=Console(stderr=True),
    )
    task = bar.add_task("run", total=total)
    bar.start()
    return (lambda cycle, _total: bar.update(task, completed=cycle)), bar.stop


@app.command("run")
def run_cmd(
    scenario: Scenario_ = None,
    seed: Annotated[
        int | None, typer.Option(metavar="N", parser=_whole, help="Run seed (default: the scenario's [run] seed).")
    ] = None,
    cycles: Cycles = None,
    responders: Annotated[
        str, typer.Option(metavar="all|none", help="all | none (nobody responds: the baseline).")
    ] = "all",
    police: Annotated[
        str | None,
        typer.Option(
            metavar="METHOD",
            help=f"{_methods('offered_methods')}, or a plug-in learner: package.module:Class, "
            "path/to/file.py:Class or an installed rescue_des.learners name (default: the scenario's).",
        ),
    ] = None,
    coefficients: Annotated[
        Path | None,
        typer.Option(metavar="FILE", help="α store (JSON): loaded at the start if it exists, saved at the end."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    rerun: Annotated[
        Path | None, typer.Option("--rerun", metavar="FILE.rrd", help="Write the Rerun recording here.")
    ] = None,
    mcap: Annotated[
        Path | None, typer.Option("--mcap", metavar="FILE.mcap", help="Write the MCAP recording here.")
    ] = None,
    no_record: Annotated[bool, typer.Option("--no-record", help="Write no recording.")] = False,
    map_dir: MapDirs = None,
) -> None:
    """Run one simulation and print its score (a table, or --json)."""
    from rescue_des.atomic import check_output_file
    from rescue_des.runner import default_recording_paths, run

    _choice("--responders", responders, ("all", "none"))
    _police_method("--police", police, "offered_methods")
    _bounded("--cycles", cycles, 1, MAX_CYCLES)
    _bounded("--seed", seed, 0, MAX_SEED)
    if no_record and (rerun is not None or mcap is not None):
        named = "--rerun" if rerun is not None else "--mcap"
        raise UsageError(f"--no-record and {named}: give one (no recording, or a recording to that file)")
    scen = scenario_at(scenario)
    run_seed = scen.run.seed if seed is None else seed
    method = police or scen.police.coefficients
    if police is None:
        _police_method("key police.coefficients", method, "offered_methods", scen)
    if coefficients is not None and method == "none":
        raise UsageError(
            "--coefficients: police 'none' has no coefficients to load or save; give --police METHOD or drop --coefficients"
        )
    stored = None
    if coefficients is not None:
        if coefficients.is_dir():
            from rescue_des.errors import CoefficientsError

            raise CoefficientsError(
                "--coefficients: is a folder, expected a coefficient store (JSON)", path=coefficients
            )
        if coefficients.exists():
            from rescue_des.police.coefficients import check_method, load_coefficients

            stored = load_coefficients(coefficients)
            check_method(stored, method, coefficients)
        check_output_file(coefficients, "--coefficients", coefficients.suffix)
    rrd_path, mcap_path = (None, None)
    if not no_record:
        default_rrd, default_mcap = default_recording_paths(
            scen, run_seed, police=_file_label(method), responders=responders
        )
        want_rrd = rerun is not None or (mcap is None and scen.recording.rerun)
        want_mcap = mcap is not None or (rerun is None and scen.recording.mcap)
        rrd_path = (rerun or default_rrd) if want_rrd else None
        mcap_path = (mcap or default_mcap) if want_mcap else None
    for path, option, suffix in ((rrd_path, "--rerun", ".rrd"), (mcap_path, "--mcap", ".mcap")):
        if path is not None:
            check_output_file(path, option if path in (rerun, mcap) else "[recording] directory", suffix)
    total = cycles or scen.run.cycles
    progress, stop = _progress_bar(total, not as_json)
    try:
        result = run(
            scen,
            seed=run_seed,
            cycles=cycles,
            responders=responders,
            police=method,
            coefficients=stored,
            rerun=rrd_path,
            mcap=mcap_path,
            progress=progress,
        )
    finally:
        stop()
    if coefficients is not None and result.coefficients is not None:
        from rescue_des.police.coefficients import save_coefficients

        save_coefficients(coefficients, result.coefficients)
    if as_json:
        print(json.dumps(result.to_dict()))
        return
    _print_result(result)


def _print_result(result) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{result.scenario} · seed {result.seed} · police {result.police}", show_header=False)
    rows = [
        ("score (legacy)", f"{result.score:.2f}"),
        ("score (RSL21)", f"{result.score_rsl21:.2f}"),
        ("civilians alive", f"{result.civilians_alive} / {result.civilians}"),
        ("humans alive", f"{result.humans_alive} / {result.humans}"),
        ("burnt buildings", str(result.burnt_buildings)),
        ("blocked roads start → end", f"{result.blocked_roads_start} → {result.blocked_roads_end}"),
        ("decisions / α updates", f"{result.decisions} / {result.coefficient_updates}"),
        ("messages", str(result.messages)),
        ("cycles", str(result.cycles)),
        ("wall time", f"{result.wall_s:.2f} s"),
    ]
    rows += [(f"recording ({k})", v) for k, v in result.recordings.items()]
    for key, value in rows:
        table.add_row(key, value)
    Console().print(table)


Record = Annotated[str, typer.Option(metavar="last|all|none", help="Recordings: last (the last run), all, none.")]
Resume = Annotated[bool, typer.Option(help="Continue an interrupted chain in --out at its next run (same settings).")]
Force = Annotated[bool, typer.Option(help="Replace the chain already in --out (its results, stores, recordings).")]


@app.command("learn")
def learn_cmd(
    scenario: Scenario_ = None,
    method: Annotated[
        str,
        typer.Option(
            metavar="METHOD",
            help=f"{_methods('coefficient_methods')} (a fixed α repeats), or a plug-in learner: "
            "package.module:Class, path/to/file.py:Class or an installed rescue_des.learners name.",
        ),
    ] = ...,
    gamma: Annotated[
        float | None, typer.Option(metavar="G", help="PRL learning rate γ (default: the scenario's).")
    ] = None,
    runs: Annotated[int, typer.Option(metavar="N", parser=_whole, help=f"Runs in the chain, 1-{MAX_RUNS:,}.")] = 10,
    out: Annotated[Path, typer.Option(metavar="DIR", help="Folder for results.json, coefficients/, plots.")] = Path(
        "out/learn"
    ),
    resume: Resume = False,
    force: Force = False,
    record: Record = "last",
    cycles: Cycles = None,
    map_dir: MapDirs = None,
) -> None:
    """A learning chain: each run starts from the coefficients the previous one ended with."""
    from rescue_des.atomic import check_output_folder
    from rescue_des.experiment_plots import alpha_trajectory, learning_curve
    from rescue_des.experiments import ChainSpec, check_chain_folder, run_chain

    _police_method("--method", method, "coefficient_methods")
    _bounded("--runs", runs, 1, MAX_RUNS)
    _bounded("--cycles", cycles, 1, MAX_CYCLES)
    if gamma is not None and not 0 < gamma <= MAX_GAMMA:
        raise UsageError(f"--gamma: expected a learning rate > 0 and <= {MAX_GAMMA:g}, got {gamma}")
    _choice("--record", record, ("last", "all", "none"))
    if resume and force:
        raise UsageError("--resume and --force: give one (continue the chain in --out, or replace it)")
    scen = scenario_at(scenario)
    check_output_folder(out, "--out")
    spec = ChainSpec(
        scen, method, runs, str(out), gamma=gamma, record=record, resume=resume, cycles=cycles, force=force
    )
    check_chain_folder(spec)  # before the header, so a refused folder prints one line only
    spec = replace(spec, force=False)  # the check has removed the old chain's files
    print(
        f"{'run':>4} {'seed':>11} {'score':>8} {'civilians':>9} {'burnt':>6} {'decisions':>9} {'α updates':>9}  mean α"
    )

    def show(row: dict) -> None:
        alpha = " ".join(f"{a:.2f}" for a in row["alpha_mean"]) if row.get("alpha_mean") else "-"
        tag = "  (resumed)" if row.get("resumed") else ""
        print(
            f"{row['run']:>4} {row['seed']:>11} {row['score']:>8.2f} {row['civilians_alive']:>9} "
            f"{row['burnt_buildings']:>6} {row['decisions']:>9} {row['coefficient_updates']:>9}  {alpha}{tag}",
            flush=True,
        )

    chain = run_chain(spec, on_row=show)
    learning_curve([chain], out / "learning_curve.png", f"{spec.name} learning chain on {scen.name}")
    alpha_trajectory(chain, out / "alpha_trajectory.png", f"{spec.name}: mean α over the runs ({scen.name})")
    print(
        f"wrote {out / 'results.json'}, {out / 'coefficients'}/, {out / 'learning_curve.png'}, {out / 'alpha_trajectory.png'}"
    )


@app.command("reproduce")
def reproduce_cmd(
    paper: Annotated[str, typer.Argument(metavar="PAPER", help="belbic | prl")],
    scenario: Annotated[
        list[Path] | None,
        typer.Option(
            metavar="FILE", help="Scenario file or map folder (repeat for several; default: the papers' settings)."
        ),
    ] = None,
    runs: Annotated[
        int | None, typer.Option(metavar="N", parser=_whole, help="Runs per chain (belbic 10, prl 15).")
    ] = None,
    jobs: Annotated[int, typer.Option(metavar="N", parser=_whole, help="Chains in parallel processes.")] = 2,
    scheduler: Annotated[
        str | None, typer.Option(metavar="ADDRESS", help="Dask scheduler address, or 'local' for a LocalCluster.")
    ] = None,
    out: Annotated[
        Path | None, typer.Option(metavar="DIR", help="Folder for table.md, results.json, plots (default: out/PAPER).")
    ] = None,
    record: Record = "last",
    cycles: Cycles = None,
    resume: Resume = False,
    force: Force = False,
    landscape_seeds: Annotated[
        int,
        typer.Option(
            metavar="N",
            parser=_whole,
            help="Seeds on which each learner's final α is placed in the landscape (0: skip).",
        ),
    ] = 10,
    map_dir: MapDirs = None,
) -> None:
    """Reproduce a paper's table: our figures beside the paper's (labelled)."""
    from rescue_des.atomic import check_output_folder
    from rescue_des.reproduce import distinct_names, reproduce_belbic, reproduce_prl

    _choice("PAPER", paper, ("belbic", "prl"))
    _bounded("--runs", runs, 2, MAX_RUNS)
    _bounded("--jobs", jobs, 1, MAX_JOBS)
    _bounded("--cycles", cycles, 1, MAX_CYCLES)
    _choice("--record", record, ("last", "all", "none"))
    if landscape_seeds != 0:
        _bounded("--landscape-seeds", landscape_seeds, 2, 1000)
    if resume and force:
        raise UsageError("--resume and --force: give one (continue the chains in --out, or replace them)")
    if paper == "belbic" and scenario and len(scenario) > 1:
        raise UsageError("--scenario: belbic takes one scenario")
    # a scenario that cannot be read, or two of one name, are refused before --out is made
    distinct_names([scenario_at(file) for file in scenario or []], scenario or [])
    folder = check_output_folder(out or Path("out") / paper, "--out")
    _reach_scheduler(scheduler)  # before --force deletes anything
    kw = dict(
        jobs=jobs,
        scheduler=scheduler,
        cycles=cycles,
        resume=resume,
        force=force,
        record=record,
        landscape_seeds=landscape_seeds,
    )
    if paper == "belbic":
        table = reproduce_belbic(folder, scenario[0] if scenario else None, runs or 10, **kw)
    else:
        table = reproduce_prl(folder, scenario or None, runs or 15, **kw)
    print(table)
    print(f"wrote {folder / 'table.md'}, {folder / 'results.json'} and plots in {folder}")


@app.command("landscape")
def landscape_cmd(
    scenario: Annotated[
        Path,
        typer.Argument(
            metavar="SCENARIO",
            help="Scenario .toml, map folder or shipped scenario's name (virtual_city: the embedded city); "
            "required, as a sweep is hundreds of runs.",
        ),
    ],
    seeds: Annotated[
        int, typer.Option(metavar="N", parser=_whole, help="Seeds per row, 2-1,000 (the same for every row: paired).")
    ] = 10,
    seed_start: Annotated[
        int, typer.Option(metavar="K", parser=_whole, help="Number of the first seed; another start gives fresh seeds.")
    ] = 1,
    alphas: Annotated[
        Path | None,
        typer.Option(
            metavar="FILE",
            help='JSON list of {"name": ..., "alpha": [8 numbers from 0 to 1e6]} (default: the built-in family).',
        ),
    ] = None,
    store: Annotated[
        list[Path] | None,
        typer.Option(metavar="FILE", help="A coefficient store as a row (each police its own α, fixed); repeatable."),
    ] = None,
    jobs: Annotated[
        int, typer.Option(metavar="N", parser=_whole, help=f"Runs in parallel processes, 1-{MAX_JOBS}.")
    ] = 2,
    scheduler: Annotated[
        str | None, typer.Option(metavar="ADDRESS", help="Dask scheduler address, or 'local' for a LocalCluster.")
    ] = None,
    cycles: Cycles = None,
    out: Annotated[
        Path, typer.Option(metavar="DIR", help="Folder for landscape.json, landscape.md, landscape.png, runs.jsonl.")
    ] = Path("out/landscape"),
    resume: Annotated[bool, typer.Option(help="Keep the runs already in --out/runs.jsonl and do the rest.")] = False,
    force: Annotated[bool, typer.Option(help="Replace the landscape already in --out.")] = False,
    map_dir: MapDirs = None,
) -> None:
    """Fixed α vectors on the same seeds, ranked, each against uniform paired: is there anything to learn here?"""
    from rescue_des.atomic import check_output_folder
    from rescue_des.landscape import (
        check_landscape_folder,
        default_family,
        landscape_seeds,
        markdown,
        read_alpha_file,
        run_landscape,
        store_rows,
    )

    _bounded("--seeds", seeds, 2, 1000)
    _bounded("--seed-start", seed_start, 1, MAX_RUNS)
    _bounded("--jobs", jobs, 1, MAX_JOBS)
    _bounded("--cycles", cycles, 1, MAX_CYCLES)
    if resume and force:
        raise UsageError("--resume and --force: give one (go on with the landscape in --out, or replace it)")
    scen = scenario_at(scenario)
    rows = read_alpha_file(alphas) if alphas is not None else default_family()
    rows += store_rows(store or [])
    check_output_folder(out, "--out")
    _reach_scheduler(scheduler)  # before --force deletes anything
    check_landscape_folder(out, resume=resume, force=force)
    seed_list = landscape_seeds(scen, seeds, seed_start)

    def show(result: dict, n: int, total: int) -> None:
        print(f"[{n}/{total}] {result['row']:<24} seed {result['seed']:>11}  score {result['score']:7.2f}", flush=True)

    summary = run_landscape(
        scen, rows, seed_list, out, jobs=jobs, scheduler=scheduler, cycles=cycles, resume=resume, on_run=show
    )
    print(markdown(summary))
    print(f"wrote {out / 'landscape.json'}, {out / 'landscape.md'}, {out / 'landscape.png'}")


@app.command("analyze")
def analyze_cmd(
    recording: Annotated[
        Path, typer.Argument(metavar="FILE.mcap", help="A .mcap recording (a partial one is read up to where it ends)")
    ],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    plots: Annotated[
        Path | None, typer.Option(metavar="DIR", help="Write PNG plots (score, α, messages, decisions) here.")
    ] = None,
) -> None:
    """Per police: decisions, paths cleared, cycles to clear, final α, rewards; score curve; messages."""
    from rescue_des.analysis import main as analyze_main
    from rescue_des.atomic import check_output_folder

    if plots is not None:
        check_output_folder(plots, "--plots")
    code = analyze_main(recording, as_json=as_json, plots=plots)
    if code:
        raise typer.Exit(code)


@app.command("view")
def view_cmd(
    recording: Annotated[Path, typer.Argument(metavar="FILE.rrd", help="A .rrd recording")],
    screenshot: Annotated[
        Path | None,
        typer.Option(metavar="PNG", help="Render the viewer to this PNG and quit (needs a display, e.g. Xvfb)."),
    ] = None,
    web: Annotated[
        bool,
        typer.Option(
            "--web", help="Serve it to Rerun's web viewer on 127.0.0.1 and print the URL (no display needed)."
        ),
    ] = False,
    port: Annotated[int, typer.Option(metavar="N", parser=_whole, help="--web: the web viewer's HTTP port.")] = 9090,
    grpc_port: Annotated[
        int, typer.Option(metavar="N", parser=_whole, help="--web: the port the recording is streamed from.")
    ] = 9876,
) -> None:
    """Open the Rerun viewer on a recording (its stored blueprint lays out map, scores, α and logs)."""
    from rescue_des.record.viewer import serve_web, view_native

    _bounded("--port", port, 1, 65535)
    _bounded("--grpc-port", grpc_port, 1, 65535)
    if web:
        if screenshot is not None:
            raise UsageError("--web and --screenshot: give one (a browser takes the screenshot with --web)")
        raise typer.Exit(serve_web(recording, port, grpc_port))
    raise typer.Exit(view_native(recording, screenshot))


@map_app.command("info")
def map_info_cmd(
    target: Scenario_ = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    map_dir: MapDirs = None,
) -> None:
    """Counts and size of a map: nodes, roads, paths, buildings, population, blockades."""
    from rescue_des.city.summary import map_info

    scenario, prepared, blocks = _prepared_from(target)
    info = map_info(prepared, blocks, scenario.disaster.passage_width, _lanes(scenario, prepared))
    if as_json:
        print(json.dumps(info))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=prepared.city.name, show_header=False)
    for key, value in info.items():
        table.add_row(key, str(value))
    Console().print(table)


def _lanes(scenario, prepared):
    """The lanes the scenario's passage rule reads (None: the width rule)."""
    from rescue_des.hazards.collapse import lanes_for

    return lanes_for(scenario.disaster.passage, prepared.city.road_lanes)


@map_app.command("render")
def map_render_cmd(
    target: Scenario_ = None,
    out: Annotated[Path, typer.Option("--out", metavar="FILE.png", help="PNG file to write.")] = ...,
    map_dir: MapDirs = None,
) -> None:
    """Draw roads by width, buildings, refuges, blocked roads and police partitions to a PNG."""
    from rescue_des.atomic import check_output_file
    from rescue_des.render import render_city

    check_output_file(out, "--out", ".png")
    scenario, prepared, blocks = _prepared_from(target)
    render_city(
        prepared,
        out,
        block_width=blocks,
        passage_width=scenario.disaster.passage_width,
        lanes=_lanes(scenario, prepared),
    )
    print(out)


@scenario_app.command("schema")
def scenario_schema_cmd() -> None:
    """Print the JSON Schema of scenario files."""
    from rescue_des.scenario import json_schema

    print(json_schema())


@scenario_app.command("check")
def scenario_check_cmd(
    file: Annotated[Path, typer.Argument(metavar="FILE", help="Scenario .toml (or a shipped scenario's name)")],
    map_dir: MapDirs = None,
) -> None:
    """Validate a scenario file and the map it names."""
    from rescue_des.city.load import load_city
    from rescue_des.scenario import load_scenario
    from rescue_des.scenarios_index import by_name
    from rescue_des.scripts import check_script

    scenario = load_scenario(by_name(file) or file)
    city = load_city(scenario)
    check_script(scenario, city)  # what a run checks before it starts
    print(f"{file}: ok ({scenario.map.format} map, {city.n_buildings} buildings, {city.n_roads} roads)")


@scenario_app.command("list")
def scenario_list_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON list.")] = False,
    map_dir: MapDirs = None,
) -> None:
    """The shipped scenarios (run one by name: rescue-des run NAME) and whether their maps are found."""
    from rescue_des.scenarios_index import listing, shipped_dir

    rows = listing()
    if as_json:
        print(json.dumps(rows))
        return
    print(f"Shipped scenarios ({shipped_dir()}); run one by name, e.g. rescue-des run {rows[0]['name']}:")
    for row in rows:
        if row["map"] == "generated":
            where = "generated city"
        elif row["found"]:
            where = f"{row['map']} map {row['map_path']}, found at {row['found']}"
        else:
            where = f"{row['map']} map {row['map_path']}, not found (--map-dir, or rescue-des maps fetch)"
        print(f"  {row['name']:<16} {row['description'] or '-'}")
        print(f"  {'':<16} {where}")


@maps_app.command("list")
def maps_list_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    map_dir: MapDirs = None,
) -> None:
    """The maps that can be fetched, which are installed, and the map search path."""
    from rescue_des.city.fetch import listing, load_manifest, size_text

    info = listing(load_manifest())
    if as_json:
        print(json.dumps(info))
        return
    print(f"RoboCup Rescue server maps (rescue-des maps fetch NAME installs one into {info['target']}):")
    for row in info["maps"]:
        if row["installed"] is None:
            state = "not installed"
        elif row["differs"] is None:
            state = f"installed at {row['installed']}"
        else:
            state = f"at {row['installed']}, not the pinned files ({row['differs']})"
        print(f"  {row['name']:<20} {row['format']:<7} {size_text(row['bytes']):>9}  {state}")
        if row["note"]:
            print(f"  {'':<20} {row['note']}")
    if info["local"]:
        print("Other maps on the search path:")
        for row in info["local"]:
            print(f"  {row['name']:<20} {row['format']:<7} {'':>9}  {row['installed']}")
    print("Map search path (--map-dir, $RESCUE_DES_MAPS, ./maps, the user's map folder, ../shared/maps):")
    for folder in info["search_path"]:
        print(f"  {folder}")


@maps_app.command("fetch")
def maps_fetch_cmd(
    names: Annotated[
        list[str], typer.Argument(metavar="NAME", help="Map names (rescue-des maps list), e.g. VC-legacy")
    ],
    force: Annotated[bool, typer.Option(help="Replace a folder of that name that is not the pinned map.")] = False,
    base_url: Annotated[
        str | None,
        typer.Option(
            metavar="URL",
            help="Download from this mirror (default: $RESCUE_DES_MAPS_URL, else the server's repository).",
        ),
    ] = None,
    map_dir: MapDirs = None,
) -> None:
    """Download maps of the RoboCup Rescue server repository at a pinned commit, SHA-256 checked, into
    the first --map-dir / $RESCUE_DES_MAPS folder, else the user's map folder."""
    from rescue_des.city.fetch import base_url as check_base
    from rescue_des.city.fetch import fetch, load_manifest, resolve, size_text, target_root

    maps = load_manifest()
    entries = [resolve(name, maps) for name in names]  # every name known before anything is downloaded
    check_base(base_url)
    for entry in entries:
        folder, fetched = fetch(entry, target_root(), base_url, force=force)
        if fetched:
            print(
                f"{entry.name}: {len(entry.files)} files, {size_text(entry.size)}, SHA-256 checked, installed at {folder}"
            )
        else:
            print(f"{entry.name}: already installed at {folder} (the pinned files)")


def _reach_scheduler(scheduler: str | None) -> None:
    """A Dask scheduler that cannot be reached is one line before any output is touched."""
    if scheduler is None or scheduler == "local":
        return
    from rescue_des.experiments import connect

    connect(scheduler).close()


def _usage_line(exc: typer.TyperException, args: Sequence[str]) -> str:
    """typer's (vendored click's) usage error as one line: the command, what is wrong, where help is."""
    ctx = getattr(exc, "ctx", None)
    command = getattr(ctx, "command_path", "") or _command_named(args)
    text = " ".join(exc.format_message().split())
    return f"error: {command}: {text} (see '{command} --help')"


def _command_named(args: Sequence[str]) -> str:
    """The command an argument list names, for an error that lost its context (``run --seed``
    with no value is found by the option parser, before the command's context exists)."""
    import typer.main

    command, path = typer.main.get_command(app), ["rescue-des"]
    for arg in args:
        sub = getattr(command, "commands", {}).get(arg)
        if sub is not None:
            command, path = sub, [*path, arg]
        elif not arg.startswith("-") and not getattr(command, "commands", None):
            break  # an argument of the command itself
    return " ".join(path)


def _take_signals():
    """SIGTERM raises ``Terminated`` while the command runs, as Ctrl-C raises KeyboardInterrupt,
    both noted (``errors.RAISED``); a signal that is ignored stays so, and off the main thread
    nothing changes. Returns what puts the old handlers back."""
    import signal
    import threading

    from rescue_des.errors import RAISED, raise_interrupt, raise_terminated

    RAISED.clear()
    if threading.current_thread() is not threading.main_thread():
        return RAISED.clear
    previous = {}
    for name, handler in (("SIGINT", raise_interrupt), ("SIGTERM", raise_terminated)):
        signum = getattr(signal, name, None)
        if signum is not None and signal.getsignal(signum) not in (signal.SIG_IGN, None):
            previous[signum] = signal.signal(signum, handler)

    def restore() -> None:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        RAISED.clear()  # a caller in this process (a test) starts afresh

    return restore


def _pipe_closed(exc: SystemExit) -> bool:
    """The exit with which typer and rich answer a closed pipe on stdout (``rescue-des analyze … | head``):
    ``SystemExit(1)``, raised while the write's EPIPE is handled."""
    import errno

    cause = exc.__context__
    return isinstance(cause, OSError) and cause.errno == errno.EPIPE


def _closed_pipe() -> int:
    """Quiet, as a program killed by SIGPIPE is: what is left for stdout goes nowhere, exit 141."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.__stdout__.fileno())  # the interpreter's last flush then has nowhere to fail
    except (AttributeError, OSError, ValueError):
        pass
    return 141


def main(argv: Sequence[str] | None = None) -> int:
    """The entry point; returns the exit code: 0, 2 (a mistake, one line on stderr), 130 (Ctrl-C),
    143 (SIGTERM, taken as Ctrl-C) or 141 (stdout closed, as by ``| head``)."""
    from typer._click.exceptions import NoArgsIsHelpError  # typer is pinned to the range this is tested with

    args = list(argv) if argv is not None else sys.argv[1:]
    restore = lambda: None  # noqa: E731 - replaced once the signals are taken
    try:
        restore = _take_signals()
        code = app(args=args, prog_name="rescue-des", standalone_mode=False)
    except RescueDesError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(f"{exc.verb} {exc}", file=sys.stderr)
        return exc.exit_code
    except NoArgsIsHelpError as exc:
        print(exc.ctx.get_help() if exc.ctx is not None else exc.format_message(), file=sys.stderr)
        return 2
    except typer.TyperException as exc:
        print(_usage_line(exc, args), file=sys.stderr)
        return exc.exit_code if exc.exit_code != 1 else 2
    except typer.Abort:
        print("error: aborted", file=sys.stderr)
        return 2
    except STOPS as exc:  # SIGTERM anywhere, or Ctrl-C before typer had started
        term = isinstance(exc, Terminated)
        print(f"{'terminated (SIGTERM)' if term else 'interrupted'} {_OUTSIDE_A_RUN}", file=sys.stderr)
        return 143 if term else 130
    except OSError as exc:  # a write no check could foresee (a disk that filled): one line naming the file
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}cannot read or write ({exc.strerror or exc})", file=sys.stderr)
        return 2
    except SystemExit as exc:
        if _pipe_closed(exc):
            return _closed_pipe()
        raise
    finally:
        restore()
    try:
        sys.stdout.flush()  # here, not at exit, where a closed pipe would be a message and exit 120
    except BrokenPipeError:
        return _closed_pipe()
    if code == 130:  # typer turns a Ctrl-C outside a run (loading, plotting) into exit code 130
        print(f"interrupted {_OUTSIDE_A_RUN}", file=sys.stderr)
    return code or 0


_OUTSIDE_A_RUN = "outside a run; what was finished is saved (a chain goes on with --resume)"


if __name__ == "__main__":
    sys.exit(main())
