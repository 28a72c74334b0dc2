"""The papers' experiments with one command each: BELBIC's Table I and PRL's Tables 1–2.

Our figures are computed from our runs only; the papers' figures (``papers.py``) are printed
beside them, labelled, and never enter a computation.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from rescue_des.atomic import write_json_atomic, write_text_atomic
from rescue_des.city.load import scenario_at
from rescue_des.errors import UsageError
from rescue_des.experiment_plots import alpha_trajectory, learning_curve, method_boxes
from rescue_des.experiments import ChainSpec, check_chain_folder, execute, paired, welch
from rescue_des.papers import BELBIC_TABLE_I, PRL_TABLES
from rescue_des.scenario import Scenario, load_scenario
from rescue_des.scenarios_index import shipped_dir, shipped_path

#: the shipped scenarios (the checkout's scenarios/, or the installed package's rescue_des/scenarios)
REPO_SCENARIOS = shipped_dir()
PRL_METHODS = (
    ("expert", "expert", None),
    ("uniform", "uniform", None),
    ("prl γ=0.2", "prl", 0.2),
    ("prl γ=0.05", "prl", 0.05),
)


#: the papers' settings on their own map (RCRS's legacy Virtual City, when the map search path
#: finds it) and on the generated stand-in otherwise
PAPER_SCENARIOS = {
    "belbic": (("vc2006_belbic.toml",), ("belbic_vc.toml",)),
    "prl": (("vc2006.toml", "vc2006_b.toml"), ("virtual_city.toml", "virtual_city_b.toml")),
}
PAPERS_MAP = "vc-legacy"


def papers_scenarios(paper: str) -> tuple[list[Scenario], str]:
    """The paper's scenarios, and one line saying which map they run on and why."""
    from rescue_des.city.mapsearch import MAPS_ENV, candidates, find_map_folder

    on_map, stand_in = PAPER_SCENARIOS[paper]
    folder = shipped_dir()
    found = find_map_folder(folder, PAPERS_MAP)
    if found is not None:
        scens = [load_scenario(shipped_path(name)) for name in on_map]
        return scens, f"On the papers' own map: {PAPERS_MAP} (RoboCup 2006 Virtual City) found at {found}."
    looked = ", ".join(str(c) for c in candidates(folder, PAPERS_MAP))
    # never the embedded default in their place: the stand-ins are the papers' settings
    scens = [load_scenario(shipped_path(name)) for name in stand_in]
    return scens, (
        f"On the generated stand-in: the papers' map {PAPERS_MAP} was not found (looked in {looked}; "
        f"--map-dir DIR or ${MAPS_ENV} points to it, or `rescue-des maps fetch VC-legacy` downloads it)."
    )


def setting_line(scen: Scenario) -> str:
    """Who is on the map, counted on the city itself (a legacy map brings its own population)."""
    from rescue_des.city.load import load_city

    pop = load_city(scen).population
    return (
        f"Setting: {len(pop.ambulance_teams)} ambulance teams, {len(pop.police_forces)} police "
        f"({scen.police.free_police} free), {len(pop.fire_brigades)} fire brigades, {len(pop.civilians)} civilians, "
        f"{len(pop.fire_points)} fire points, random ignitions {scen.disaster.random_ignition_rate:g} per cycle; "
        f"seeds derived from seed {scen.run.seed} and the run number."
    )


def final_store(spec: ChainSpec) -> Path:
    """The coefficient store a learning chain ended with."""
    return Path(spec.out_dir) / "coefficients" / f"run-{spec.runs:03d}.json"


def place_in_landscape(
    scen: Scenario,
    stores: dict[str, Path],
    out: Path,
    seeds: int,
    jobs: int,
    scheduler,
    cycles: int | None,
    resume: bool,
) -> tuple[list[str], dict]:
    """Each learner's final α as a fixed row (every police its own α) on the landscape's seeds,
    beside the reference rows: where the learning ended, measured like any fixed α. With
    ``resume`` (a ``reproduce --resume``) the runs already in the folder are kept; otherwise they
    are made anew, as the chains were (runs of an older model were kept under ``--force``)."""
    from rescue_des.landscape import landscape_seeds, percent, row_cells, run_landscape, store_row

    rows = [replace(store_row(path), name=f"{label} final α") for label, path in stores.items()]
    summary = run_landscape(
        scen, rows, landscape_seeds(scen, seeds), out, jobs=jobs, scheduler=scheduler, cycles=cycles, resume=resume
    )
    lines = [
        f"Where each learner's final α sits, as a fixed α on {seeds} landscape seeds (`{out}/landscape.md`; "
        "the default family is `rescue-des landscape` with `--store`):",
        "",
        "| row | mean α (self, refuge, fire, AT, FB, PF, civ, req) | mean score | paired diff vs uniform [95 %] | p "
        "| uniform's choices changed |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for t in summary["rows"]:
        alpha, interval, p = row_cells(t, ".2f")
        lines.append(
            f"| {t['name']} | {alpha} | {t['mean']:.2f} | {interval} | {p} | {percent(t.get('choices_changed'))} |"
        )
    return [*lines, ""], summary


def reproduce_belbic(
    out: Path,
    scenario: Path | None = None,
    runs: int = 10,
    record: str = "last",
    jobs: int = 1,
    scheduler=None,
    cycles: int | None = None,
    resume: bool = False,
    force: bool = False,
    landscape_seeds: int = 10,
) -> str:
    """A BELBIC learning chain on the paper's setting; the score of each run beside Table I."""
    if scenario is not None:
        scen, where = scenario_at(scenario), f"On {scenario}."
    else:
        (scen,), where = papers_scenarios("belbic")
    common = dict(cycles=cycles, resume=resume, force=force)
    spec = ChainSpec(scen, "belbic", runs, str(out / "chain"), record=record, label="belbic", **common)
    # the same seeds with every α = 1: the comparison the learning has to win, run beside it
    base_spec = ChainSpec(scen, "uniform", runs, str(out / "uniform"), record="none", label="uniform", **common)
    chain, base = execute(_checked([spec, base_spec]), jobs=jobs, scheduler=scheduler)
    paper = dict(zip(BELBIC_TABLE_I["runs"], BELBIC_TABLE_I["score"], strict=True))
    lines = [
        f"# BELBIC, {scen.name}: score of each run of a learning chain",
        "",
        where,
        "",
        setting_line(scen),
        "",
        "| run | BELBIC score | civilians alive | α updates | uniform α, same seed | paper (Table I) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row, ref_row in zip(chain.rows, base.rows, strict=True):
        ref = paper.get(row["run"])
        lines.append(
            f"| {row['run']} | {row['score']:.2f} | {row['civilians_alive']} | {row['coefficient_updates']} | "
            f"{ref_row['score']:.2f} | {'' if ref is None else f'{ref:.1f} (paper)'} |"
        )
    scores, uniform = np.array(chain.scores), np.array(base.scores)
    first, rest = scores[: min(2, len(scores))].mean(), scores[-min(3, len(scores)) :].mean()
    t, p = welch(scores, uniform)
    diff, p_pair = paired(scores, uniform)
    late = slice(5, None) if len(scores) > 5 else slice(len(scores) // 2, None)
    diff_late, p_late = paired(scores[late], uniform[late])
    lines += [
        "",
        f"BELBIC mean {scores.mean():.2f} against uniform {uniform.mean():.2f} on the same seeds "
        f"(Welch t {t:+.2f}, p {p:.3f}; paired mean difference {diff:+.2f}, p {p_pair:.3f}); "
        f"runs {late.start + 1}–{len(scores)} paired against uniform: {diff_late:+.2f} (p {p_late:.3f}); "
        f"first two runs {first:.2f}, last three {rest:.2f}. The paper goes from 47.9 to 61.9.",
        f"Source of the paper's figures: {BELBIC_TABLE_I['source']}.",
        "",
    ]
    placement = {}
    if landscape_seeds:
        more, placement = place_in_landscape(
            scen, {"belbic": final_store(spec)}, out / "landscape", landscape_seeds, jobs, scheduler, cycles, resume
        )
        lines += more
    table = "\n".join(lines) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "table.md", table)
    write_json_atomic(
        out / "results.json",
        _jsonable(
            {
                "experiment": "belbic",
                "scenario": scen.name,
                "rows": chain.rows,
                "uniform_rows": base.rows,
                "welch_t": t,
                "welch_p": p,
                "paired_mean_difference": diff,
                "paired_p": p_pair,
                "late_runs_paired_mean_difference": diff_late,
                "late_runs_paired_p": p_late,
                "where": where,
                "landscape": placement,
                "paper": BELBIC_TABLE_I,
            }
        ),
    )
    reference = {"runs": BELBIC_TABLE_I["runs"], "score": BELBIC_TABLE_I["score"], "label": "paper, Table I"}
    learning_curve([chain, base], out / "learning_curve.png", f"BELBIC learning chain on {scen.name}", reference)
    alpha_trajectory(chain, out / "alpha_trajectory.png", f"BELBIC α over the runs ({scen.name}; paper Fig. 3)")
    return table


def _checked(specs: list[ChainSpec]) -> list[ChainSpec]:
    """Every chain's folder checked here, before any runs (not halfway, in a worker)."""
    for spec in specs:
        check_chain_folder(spec)
    return [replace(spec, force=False) for spec in specs]  # the check did the replacing


def prl_specs(
    scenarios: list[Scenario], runs: int, out: Path, record: str, cycles: int | None, resume: bool = False
) -> list[ChainSpec]:
    specs = []
    for scen in scenarios:
        for label, method, gamma in PRL_METHODS:
            folder = out / "chains" / scen.name / label.replace(" ", "_").replace("=", "")
            specs.append(
                ChainSpec(
                    scen,
                    method,
                    runs,
                    str(folder),
                    gamma=gamma,
                    label=label,
                    record=record,
                    cycles=cycles,
                    resume=resume,
                )
            )
    return specs


def distinct_names(scenarios: list[Scenario], given: list) -> None:
    """Each scenario's chains go in ``out/chains/NAME``: two of one name (``given``: where each
    came from) would share them, so they are refused in one line."""
    named: dict[str, object] = {}
    for scen, where in zip(scenarios, given, strict=True):
        if scen.name in named:
            raise UsageError(
                f"--scenario: {named[scen.name]} and {where} are both named {scen.name!r}, and each scenario's "
                "chains go in a folder of its name: give one a scenario file with another name"
            )
        named[scen.name] = where


def reproduce_prl(
    out: Path,
    scenarios: list[Path] | None = None,
    runs: int = 15,
    jobs: int = 1,
    scheduler=None,
    record: str = "last",
    cycles: int | None = None,
    resume: bool = False,
    force: bool = False,
    landscape_seeds: int = 10,
) -> str:
    """The PRL paper's comparison: expert, uniform, PRL γ=0.2 and γ=0.05, ``runs`` runs each, per scenario."""
    if scenarios:
        scens, where = [scenario_at(p) for p in scenarios], "On " + ", ".join(str(p) for p in scenarios) + "."
        distinct_names(scens, scenarios)
    else:
        scens, where = papers_scenarios("prl")
    specs = [replace(s, force=force) for s in prl_specs(scens, runs, out, record, cycles, resume)]
    chains = execute(_checked(specs), jobs=jobs, scheduler=scheduler)
    lines, data = [where, ""], {"experiment": "prl", "runs": runs, "scenarios": {}, "where": where}
    paper_keys = ("first", "second")
    for si, scen in enumerate(scens):
        mine = {c.spec_name: c for c in chains if c.scenario == scen.name}
        base = mine["uniform"].scores
        paper = PRL_TABLES[paper_keys[si]] if si < len(paper_keys) else {}
        lines += [
            f"## {scen.name}: {runs} runs per method",
            "",
            setting_line(scen),
            "",
            "| method | mean | variance | Welch t vs uniform | p | paired mean diff (p) | paper mean (variance) |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        entry = {}
        for label, _m, _g in PRL_METHODS:
            s = np.array(mine[label].scores)
            t, p = welch(s, base) if label != "uniform" else (float("nan"), float("nan"))
            diff, p_pair = paired(s, base) if label != "uniform" else (float("nan"), float("nan"))
            ref = paper.get(label)
            ref_text = f"{ref[0]:.2f} ({ref[1]:.2f}) (paper)" if ref else "—"
            pair_text = "" if np.isnan(diff) else f"{diff:+.2f} ({'—' if np.isnan(p_pair) else f'{p_pair:.3f}'})"
            lines.append(
                f"| {label} | {s.mean():.2f} | {s.var(ddof=1) if len(s) > 1 else 0:.2f} | "
                f"{'' if np.isnan(t) else f'{t:+.2f}'} | {'' if np.isnan(p) else f'{p:.3f}'} | {pair_text} | {ref_text} |"
            )
            entry[label] = {
                "scores": s.tolist(),
                "mean": float(s.mean()),
                "variance": float(s.var(ddof=1)) if len(s) > 1 else 0.0,
                "welch_t": t,
                "welch_p": p,
                "paired_mean_difference": diff,
                "paired_p": p_pair,
                "rows": mine[label].rows,
            }
        lines += [
            "",
            "Every run's score:",
            "",
            "| run | " + " | ".join(label for label, _, _ in PRL_METHODS) + " |",
            "| --- |" + " --- |" * len(PRL_METHODS),
        ]
        for k in range(runs):
            lines.append(
                f"| {k + 1} | " + " | ".join(f"{mine[label].scores[k]:.2f}" for label, _, _ in PRL_METHODS) + " |"
            )
        lines.append("")
        if landscape_seeds:
            stores = {
                spec.label: final_store(spec)
                for spec in specs
                if spec.scenario.name == scen.name and spec.method in ("prl", "belbic")
            }
            more, data.setdefault("landscape", {})[scen.name] = place_in_landscape(
                scen, stores, out / f"landscape_{scen.name}", landscape_seeds, jobs, scheduler, cycles, resume
            )
            lines += more
        data["scenarios"][scen.name] = entry
        method_boxes(
            {label: mine[label].scores for label, _, _ in PRL_METHODS},
            out / f"scores_{scen.name}.png",
            f"PRL comparison on {scen.name} ({runs} runs per method)",
        )
        learning_curve(
            [mine[label] for label, _, _ in PRL_METHODS],
            out / f"learning_curve_{scen.name}.png",
            f"Score per run on {scen.name}",
        )
        alpha_trajectory(
            mine["prl γ=0.05"], out / f"alpha_trajectory_{scen.name}.png", f"PRL γ=0.05 α over the runs ({scen.name})"
        )
    lines.append(f"Paper figures: {PRL_TABLES['source']}; labelled (paper), never used in a computation.")
    table = "# PRL comparison\n\n" + "\n".join(lines) + "\n"
    data["paper"] = PRL_TABLES
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "table.md", table)
    write_json_atomic(out / "results.json", _jsonable(data))
    return table


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x
