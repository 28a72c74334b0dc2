"""The α landscape: same seeds same table, rows from files and stores, one-line errors, resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rescue_des.errors import OutputError, RescueDesError
from rescue_des.landscape import (
    CLAIRVOYANT,
    NO_DEBRIS,
    Row,
    default_family,
    landscape_seeds,
    paired_interval,
    read_alpha_file,
    run_landscape,
    store_row,
)
from rescue_des.police.coefficients import save_coefficients
from rescue_des.police.features import N_FEATURES
from rescue_des.scenario import Scenario
from tests.conftest import assert_one_line_error

CYCLES = 40


def small() -> Scenario:
    return Scenario().with_changes(**{"map.generate.buildings": 300, "population.civilians": 20})


def test_default_family_is_wide_and_fixed():
    rows = default_family()
    names = [r.name for r in rows]
    assert len(names) == len(set(names)) >= 34
    assert all(r.police == "fixed" and len(r.alpha) == N_FEATURES for r in rows)
    assert {"distance only", "counts only", "self only"} <= set(names)
    assert sum(name.startswith("random α") for name in names) == 12
    assert [r.alpha for r in default_family()] == [r.alpha for r in rows]  # the same family every time
    random_alpha = np.array([r.alpha for r in rows if r.name.startswith("random α")])
    assert random_alpha.min() >= 0.1 - 1e-9 and random_alpha.max() <= 10 + 1e-9


def test_paired_interval_by_hand():
    a, b = [3.0, 5.0, 4.0, 6.0], [1.0, 2.0, 2.0, 3.0]  # differences 2, 3, 2, 3
    mean, lo, hi, p = paired_interval(a, b)
    half = 3.182446 * np.std([2, 3, 2, 3], ddof=1) / 2  # t(0.975, 3) · sd / √4
    assert mean == 2.5 and lo == pytest.approx(2.5 - half) and hi == pytest.approx(2.5 + half)
    assert 0 < p < 0.01


@pytest.mark.slow
def test_same_seeds_same_table(tmp_path):
    scen = small()
    rows = [Row("self ×5", "fixed", (5.0, 1, 1, 1, 1, 1, 1, 1))]
    seeds = landscape_seeds(scen, 2)
    first = run_landscape(scen, rows, seeds, tmp_path / "a", cycles=CYCLES)
    again = run_landscape(scen, rows, seeds, tmp_path / "b", cycles=CYCLES)
    assert first == again
    assert len(first["rows"]) == 7  # six references + the row
    assert {r["name"] for r in first["rows"]} >= {
        "uniform",
        "expert",
        "police standing still",
        "random order",
        NO_DEBRIS,
        CLAIRVOYANT,
    }
    uniform = next(r for r in first["rows"] if r["name"] == "uniform")
    assert uniform["diff_vs_uniform"] == 0.0 and len(uniform["scores"]) == 2
    table = json.loads((tmp_path / "a" / "landscape.json").read_text())
    assert table["rows"] == first["rows"] and (tmp_path / "a" / "landscape.png").stat().st_size > 1000
    digests = [json.loads(line)["digest"] for line in (tmp_path / "a" / "runs.jsonl").read_text().splitlines()]
    assert len(digests) == 14 and len(set(digests)) == 14  # every run its own: rows and seeds differ


@pytest.mark.slow
def test_each_row_says_how_many_of_uniforms_choices_its_alpha_would_change(tmp_path):
    """Uniform's decisions are logged with its runs and every row with an α is scored on them:
    α = 1 itself (a row named otherwise) changes none, a row of its own α some share, the
    references that change the world rather than the α (random order, no debris) none is said."""
    scen = small()
    rows = [Row("ones", "fixed", (1.0,) * N_FEATURES), Row("refuge only", "fixed", (0, 1.0, 0, 0, 0, 0, 0, 0))]
    summary = run_landscape(scen, rows, landscape_seeds(scen, 2), tmp_path, cycles=CYCLES)
    by_name = {r["name"]: r for r in summary["rows"]}
    assert by_name["ones"]["choices_changed"] == 0.0
    assert 0.0 < by_name["refuge only"]["choices_changed"] <= 1.0
    assert 0.0 <= by_name["expert"]["choices_changed"] <= 1.0
    for name in ("uniform", "random order", NO_DEBRIS, CLAIRVOYANT, "police standing still"):
        assert by_name[name]["choices_changed"] is None
    assert "uniform's choices changed" in (tmp_path / "landscape.md").read_text()
    logged = [json.loads(line) for line in (tmp_path / "runs.jsonl").read_text().splitlines()]
    uniform_runs = [r for r in logged if r["row"] == "uniform"]
    assert all(len(r["choices"]) == r["decisions"] > 0 for r in uniform_runs)
    assert all("choices" not in r for r in logged if r["row"] != "uniform")
    # a run log of an earlier version has no choices: it resumes as it is, with nothing said
    (tmp_path / "runs.jsonl").write_text(
        "".join(json.dumps({k: v for k, v in r.items() if k != "choices"}) + "\n" for r in logged)
    )
    seen = []
    again = run_landscape(
        scen,
        rows,
        landscape_seeds(scen, 2),
        tmp_path,
        cycles=CYCLES,
        resume=True,
        on_run=lambda r, n, t: seen.append(r),
    )
    assert not seen and all(r["choices_changed"] is None for r in again["rows"])
    # choices of another shape in a log (edited by hand, or of another tool) are left out, not a traceback
    odd = [
        {**r, "choices": [5, [1, 2, 3, 4], "x", [0, 1, [1], [[1] * N_FEATURES]]]} if r["row"] == "uniform" else r
        for r in logged
    ]
    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in odd))
    again = run_landscape(scen, rows, landscape_seeds(scen, 2), tmp_path, cycles=CYCLES, resume=True)
    assert all(r["choices_changed"] is None for r in again["rows"])


@pytest.mark.slow
def test_resume_runs_only_what_is_missing_and_a_used_folder_is_kept(tmp_path):
    scen = small()
    rows = [Row("fire ×5", "fixed", (1, 1, 5.0, 1, 1, 1, 1, 1))]
    seeds = landscape_seeds(scen, 2)
    done = run_landscape(scen, rows, seeds, tmp_path, cycles=CYCLES)
    log = tmp_path / "runs.jsonl"
    lines = log.read_text().splitlines()
    log.write_text("\n".join(lines[:8]) + "\n" + lines[8][: len(lines[8]) // 2])  # an interrupted write
    seen = []
    again = run_landscape(
        scen, rows, seeds, tmp_path, cycles=CYCLES, resume=True, on_run=lambda r, n, t: seen.append(r)
    )
    assert len(seen) == 6 and again == done
    from rescue_des.landscape import check_landscape_folder

    with pytest.raises(OutputError, match="--resume goes on with them, --force replaces them"):
        check_landscape_folder(tmp_path, resume=False, force=False)
    check_landscape_folder(tmp_path, resume=False, force=True)
    assert not log.exists()


@pytest.mark.slow
def test_resume_runs_anew_what_an_edited_scenario_of_the_same_name_changes(tmp_path):
    scen = small()
    rows: list[Row] = []
    seeds = landscape_seeds(scen, 2)
    run_landscape(scen, rows, seeds, tmp_path, cycles=CYCLES)
    edited = scen.with_changes(**{"police.clear_rate": 5.0})  # same name, other content
    assert edited.name == scen.name and edited.content_sha256() != scen.content_sha256()
    seen = []
    again = run_landscape(
        edited, rows, seeds, tmp_path, cycles=CYCLES, resume=True, on_run=lambda r, n, t: seen.append(r)
    )
    assert len(seen) == 12  # all six references on both seeds: none of the old runs is reused
    fresh = run_landscape(edited, rows, seeds, tmp_path / "fresh", cycles=CYCLES)
    assert again["rows"] == fresh["rows"]


def test_a_store_is_a_row_of_per_police_alpha(tmp_path):
    path = save_coefficients(
        tmp_path / "prl.json",
        {"method": "prl", "police": {"0": {"method": "prl", "alpha": [2.0] * 8}, "1": {"alpha": [1.0] * 8}}},
    )
    row = store_row(path)
    assert row.kind == "store" and row.police == "fixed"
    assert row.coefficients()["police"] == {"0": {"alpha": [2.0] * 8}, "1": {"alpha": [1.0] * 8}}
    assert row.shown_alpha() == [1.5] * 8


@pytest.mark.parametrize(
    ("content", "needles"),
    [
        ("not json", ["line 1, column 1"]),
        ("{}", ["non-empty JSON list"]),
        ("[3]", ["[0]", "object"]),
        ('[{"name": "a", "alpha": [1, 1]}]', ["[0].alpha", "8 numbers", "2 values"]),
        ('[{"name": "a", "alpha": [1, 1, 1, 1, 1, 1, 1, -1]}]', ["[0].alpha[7]", ">= 0"]),
        ('[{"name": "a", "alpha": [1, 1, 1, 1, 1, 1, 1, true]}]', ["[0].alpha[7]"]),
        ('[{"name": "a", "alpha": [0, 0, 0, 0, 0, 0, 0, 0]}]', ["[0].alpha", "every α is 0"]),
        (
            '[{"name": "a", "alpha": [1, 1, 1, 1, 1, 1, 1, 1]}, {"name": "a", "alpha": [2, 1, 1, 1, 1, 1, 1, 1]}]',
            ["[1].name", "twice"],
        ),
        ('[{"name": "a", "alpha": [1, 1, 1, 1, 1, 1, 1, 1], "gamma": 1}]', ["[0].gamma", "unknown key"]),
        ('[{"name": "uniform", "alpha": [2, 1, 1, 1, 1, 1, 1, 1]}]', ["[0].name", "reference row"]),
        ('[{"alpha": [1, 1, 1, 1, 1, 1, 1, 1]}]', ["[0].name"]),
    ],
)
def test_bad_alpha_files_get_one_line(cli, tmp_path, content, needles):
    path = tmp_path / "alphas.json"
    path.write_text(content)
    with pytest.raises(RescueDesError):
        read_alpha_file(path)
    assert_one_line_error(
        cli("landscape", "virtual_city", "--alphas", path, "--seeds", "2", "--out", tmp_path / "o"), str(path), *needles
    )


def test_rows_are_named_apart(tmp_path):
    """Two chains' final stores share a file name: their rows are told apart by their folders;
    one row given twice, or a row taking a reference's name, is an error, not a silent merge."""
    from rescue_des.landscape import _with_reference, reference_rows, store_rows

    content = {"method": "prl", "police": {"0": {"method": "prl", "alpha": [2.0] * 8}}}
    a = save_coefficients(tmp_path / "prl_a" / "coefficients" / "run-015.json", content)
    b = save_coefficients(tmp_path / "prl_b" / "coefficients" / "run-015.json", content)
    rows = store_rows([a, b])
    assert [r.name for r in rows] == [
        "store prl_a/coefficients/run-015 (prl)",
        "store prl_b/coefficients/run-015 (prl)",
    ]
    assert [r.name for r in store_rows([a])] == ["store run-015 (prl)"]
    with pytest.raises(RescueDesError, match="given twice"):
        _with_reference(store_rows([a, a]))
    fake_uniform = Row("uniform", "fixed", (2.0, 1, 1, 1, 1, 1, 1, 1))
    with pytest.raises(RescueDesError, match="reference row's name"):
        _with_reference([fake_uniform])
    as_itself = _with_reference([reference_rows()[0]])  # a reference given as itself is fine
    assert sorted(r.name for r in as_itself) == sorted(r.name for r in reference_rows())


def test_a_store_given_twice_gets_one_line(cli, tmp_path):
    store = save_coefficients(tmp_path / "s.json", {"method": "prl", "police": {"0": {"alpha": [2.0] * 8}}})
    res = cli("landscape", "virtual_city", "--store", store, "--store", store, "--seeds", "2", "--out", tmp_path / "o")
    assert_one_line_error(res, "given twice")
    assert not (tmp_path / "o" / "landscape.json").exists()


def test_bad_stores_and_options_get_one_line(cli, tmp_path):
    store = tmp_path / "s.json"
    store.write_text(json.dumps({"format": "rescue_des.coefficients", "version": 1, "method": "prl", "police": []}))
    assert_one_line_error(
        cli("landscape", "virtual_city", "--store", store, "--out", tmp_path / "o"), str(store), "police"
    )
    assert_one_line_error(cli("landscape", "virtual_city", "--seeds", "1"), "--seeds", "2")
    assert_one_line_error(cli("landscape", "virtual_city", "--jobs", "0"), "--jobs")
    assert_one_line_error(cli("landscape", "virtual_city", "--resume", "--force"), "--resume and --force")
    assert_one_line_error(
        cli("landscape", "virtual_city", "--alphas", tmp_path / "missing.json"), "missing.json", "not found"
    )


@pytest.mark.slow
def test_the_command_writes_its_table(cli, tmp_path):
    path = tmp_path / "alphas.json"
    path.write_text(json.dumps([{"name": "requests ×5", "alpha": [1, 1, 1, 1, 1, 1, 1, 5]}]))
    scen = tmp_path / "small.toml"
    scen.write_text("[map.generate]\nbuildings = 300\n[population]\ncivilians = 20\n")
    res = cli(
        "landscape", scen, "--alphas", path, "--seeds", "2", "--cycles", "30", "--jobs", "1", "--out", tmp_path / "o"
    )
    assert res.code == 0, res.err
    assert "requests ×5" in res.out and "paired diff vs uniform" in res.out
    summary = json.loads(Path(tmp_path / "o" / "landscape.json").read_text())
    assert summary["seeds"] == landscape_seeds(Scenario(), 2) and summary["cycles"] == 30


def test_no_debris_row_meets_the_same_disaster_with_every_road_open():
    """The bound row: the same quake (the same buildings broken, the same people buried and
    hurt, as the debris is drawn and then not laid), but no road blocked at any time, so the
    police have nothing to open; an aftershock lays none either."""
    from rescue_des.engine import Simulation
    from rescue_des.landscape import reference_rows

    bound = next(r for r in reference_rows() if r.name == NO_DEBRIS)
    scen = small().with_changes(
        script=[{"cycle": 10, "action": "aftershock", "intensity": 1.0}], **{"disaster.intensity": 1.0}
    )
    runs = {}
    for name, s in (("with", scen), ("without", scen.with_changes(**bound.changes))):
        sim = Simulation(s, seed=4, cycles=20)
        sim.run()
        runs[name] = sim
    with_debris, without = runs["with"], runs["without"]
    assert with_debris.physics.blocked_start > 0 and without.physics.blocked_start == 0
    assert without.world.roads.passable().all()
    assert np.array_equal(with_debris.world.brokenness, without.world.brokenness)
    assert np.array_equal(with_debris.world.damage.collapse > 0, without.world.damage.collapse > 0)


@pytest.mark.slow
def test_the_alpha_search_writes_an_alpha_file_the_landscape_reads_and_is_repeatable(tmp_path):
    """``bench/search_alpha.py`` on tiny settings: the same search seed gives the same checked α,
    the file is a valid ``--alphas`` input, and a bad argument is one line with exit 2."""
    import subprocess
    import sys

    script = str(Path(__file__).resolve().parents[1] / "bench" / "search_alpha.py")
    tiny = ["--seeds", "2", "--generations", "2", "--population", "2", "--elite", "2", "--check", "2"]
    outs = []
    for k in range(2):
        out = tmp_path / f"alphas{k}.json"
        cmd = [sys.executable, script, "scenarios/virtual_city.toml", *tiny, "--cycles", "20", "--alphas-out", str(out)]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
        assert done.returncode == 0, done.stderr
        assert "fresh seeds" in done.stdout and "generation 2:" in done.stdout
        outs.append(json.loads(out.read_text()))
    assert outs[0] == outs[1]
    rows = read_alpha_file(tmp_path / "alphas0.json")
    assert [r.name for r in rows] == ["search best 1", "search best 2"]
    assert all(len(r.alpha) == N_FEATURES and min(r.alpha) > 0 for r in rows)
    bad = subprocess.run(
        [sys.executable, script, "scenarios/virtual_city.toml", "--seeds", "1"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and bad.stderr.strip().splitlines()[-1].endswith("--seeds must be at least 2, got 1")


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, needle",
    [
        (["--elite", "5", "--population", "3"], "--elite (5) must not exceed --population (3)"),
        (["--sigma", "0"], "--sigma must be above 0, got 0.0"),
        (["--jobs", "0"], "--jobs must be at least 1, got 0"),
        (["missing.toml"], "missing.toml: file not found"),
    ],
)
def test_the_alpha_search_refuses_bad_input_in_one_line(args, needle):
    import subprocess
    import sys

    script = str(Path(__file__).resolve().parents[1] / "bench" / "search_alpha.py")
    scenario = [] if args[0].endswith(".toml") else ["scenarios/virtual_city.toml"]
    done = subprocess.run(
        [sys.executable, script, *scenario, *args],
        capture_output=True,
        text=True,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1].endswith(needle)
    assert "Traceback" not in done.stderr
