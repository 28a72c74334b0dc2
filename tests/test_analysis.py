"""analysis: MCAP -> tables, summary, plots, CLI output; truncated and killed recordings; bad input."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from conftest import assert_one_line_error, make_tiny_city
from mcap.well_known import SchemaEncoding
from mcap.writer import CompressionType, Writer

from rescue_des import analysis, load_scenario, run
from rescue_des.city.prepared import prepare_city
from rescue_des.errors import OutputError, RecordingError
from rescue_des.police.features import FEATURE_NAMES
from rescue_des.record import schemas
from rescue_des.record.mcap_read import read_mcap_content
from rescue_des.record.mcap_sink import McapSink
from rescue_des.world import POLICE_FORCE
from tests.synthetic import human_kinds, synthetic_events, synthetic_meta

CYCLES = 30
PNG = b"\x89PNG\r\n\x1a\n"
SUMMARY_KEYS = {
    "file",
    "scenario",
    "seed",
    "version",
    "cycles",
    "last_cycle",
    "partial",
    "partial_reason",
    "complete",
    "rows",
    "event_counts",
    "police",
    "decisions",
    "coefficient_updates",
    "reward",
    "signals",
    "score",
    "final",
    "messages",
    "decision_sensitivity",
}
POLICE_KEYS = {
    "police_index",
    "agent",
    "decisions",
    "reasons",
    "coefficient_updates",
    "clear_steps",
    "cleared_m2",
    "roads_cleared",
    "paths_cleared",
    "paths_cleared_from",
    "decisions_completed",
    "mean_cycles_to_clear",
    "mean_cycles_between_decisions",
    "final_alpha",
    "final_alpha_from",
    "reward",
    "signals",
}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("analysis") / "r.mcap"
    result = run(load_scenario(None), seed=1, cycles=CYCLES, mcap=path, police="expert")
    return path, result


@pytest.fixture(scope="module")
def rec(recorded):
    return analysis.load(recorded[0])


@pytest.fixture(scope="module")
def learning(tmp_path_factory):
    """A synthetic stream with CoefficientUpdates (the learning police may not exist yet) on a tiny city."""
    prepared = prepare_city(make_tiny_city(), free_police=1, seed=0)
    kind = human_kinds(prepared)
    path = tmp_path_factory.mktemp("learning") / "s.mcap"
    sink = McapSink(path)
    sink.start(synthetic_meta("tiny", 3, 24), prepared, kind, np.flatnonzero(kind == POLICE_FORCE))
    events = list(synthetic_events(prepared, cycles=24, seed=3, decide_every=3))
    for e in events:
        sink(e)
    sink.close(True)
    return analysis.load(path), events


def score_cycles(rec) -> list[int]:
    return rec.score.column("cycle").to_pylist()


# ---- tables ---------------------------------------------------------------------------------


def test_tables_match_the_run(rec, recorded):
    _, result = recorded
    assert not rec.partial and rec.complete and rec.partial_reason == ""
    assert all(isinstance(t, pa.Table) for t in rec.tables.values())
    assert rec.decisions.num_rows == result.decisions
    assert rec.score.num_rows == CYCLES
    assert score_cycles(rec) == list(range(1, CYCLES + 1))
    assert rec.messages.num_rows == result.messages
    assert rec.coefficients.num_rows == result.coefficient_updates == 0
    assert rec.last_cycle == CYCLES
    assert np.allclose(rec.score.column("score").to_numpy(), result.score_series)
    kinds = rec.events.column("kind").to_pylist()
    assert kinds.count("RoadCleared") == result.event_counts.get("RoadCleared", 0)
    assert kinds.count("CycleSummary") == CYCLES
    assert rec.metadata["seed"] == 1 and rec.metadata["cycles"] == CYCLES
    assert rec.metadata["scenario"] == result.scenario and rec.metadata["version"]
    assert isinstance(rec.metadata["scenario_config"], dict)


def test_nested_fields_are_lists_and_flattened(rec):
    d = rec.decisions
    assert pa.types.is_list(d.schema.field("alpha").type)
    assert pa.types.is_list(d.schema.field("features").type.value_type)
    for i, name in enumerate(FEATURE_NAMES):
        flat = d.column(f"alpha_{name}").to_pylist()
        assert flat == [a[i] for a in d.column("alpha").to_pylist()]
    first = d.slice(0, 1).to_pylist()[0]
    chosen = first["features"][first["candidates"].index(first["chosen_path"])]
    assert [first[f"chosen_{n}"] for n in FEATURE_NAMES] == chosen
    # no coefficient updates: the table is empty but has its typed columns
    assert rec.coefficients.num_rows == 0
    assert rec.coefficients.schema.field(f"alpha_after_{FEATURE_NAMES[0]}").type == pa.float64()
    cleared = rec.events_of("RoadCleared")
    assert cleared.column_names == ["time", "cycle", "agent", "road", "cleared_m2", "remaining_m2"]
    assert rec.log.num_rows > 0 and rec.log.column("time").to_pylist()[0] >= 0


def test_learning_recording_has_coefficients_and_rewards(learning):
    rec, events = learning
    updates = [e for e in events if e.kind == "CoefficientUpdate"]
    assert rec.coefficients.num_rows == len(updates) > 0
    assert rec.coefficients.column("signal_reward").to_pylist() == [u.signals["reward"] for u in updates]
    s = analysis.summarize(rec)
    assert s["reward"]["count"] == len(updates) == s["signals"]["reward"]["count"]
    assert s["reward"]["mean"] == pytest.approx(np.mean([u.signals["reward"] for u in updates]))
    for p in s["police"]:
        mine = [u for u in updates if u.police_index == p["police_index"]]
        if mine:
            assert p["final_alpha_from"] == "coefficients"
            assert list(p["final_alpha"].values()) == pytest.approx(list(mine[-1].alpha_after))
            assert p["reward"]["count"] == len(mine)
    # the tiny city cannot be rebuilt from the recorded scenario: paths come from the decisions
    assert {p["paths_cleared_from"] for p in s["police"]} == {"decisions"}
    assert analysis.plot(rec, rec.path.parent / "plots")


# ---- summary --------------------------------------------------------------------------------


def test_summary_figures(rec, recorded):
    _, result = recorded
    s = analysis.summarize(rec)
    assert set(s) >= SUMMARY_KEYS
    json.dumps(s, allow_nan=False)  # JSON-ready
    assert s["partial"] is False and s["decisions"] == result.decisions
    assert len(s["police"]) == rec.metadata["police"]
    for p in s["police"]:
        assert set(p) >= POLICE_KEYS
        assert p["final_alpha_from"] in ("decisions", None)
        assert p["reward"]["count"] == 0 and p["reward"]["mean"] is None
        assert p["paths_cleared_from"] == "city"  # the default city is rebuilt from the metadata
        assert p["paths_cleared"] <= p["roads_cleared"] <= p["clear_steps"]
    assert sum(p["decisions"] for p in s["police"]) == result.decisions
    assert sum(p["clear_steps"] for p in s["police"]) == result.event_counts.get("RoadCleared", 0)
    assert set(s["score"]) == {"cycle", "score", "score_rsl21", "civilians_alive"}
    assert s["score"]["cycle"] == list(range(1, CYCLES + 1))
    assert s["final"]["score"] == pytest.approx(result.score)
    assert s["final"]["civilians_alive"] == result.civilians_alive
    msgs = s["messages"]
    assert sum(m["sent"] for m in msgs.values()) == result.messages
    assert sum(m["delivered"] for m in msgs.values()) == result.messages_delivered
    for m in msgs.values():
        assert sum(m["status"].values()) == m["sent"]
        assert m["dropped"] == m["sent"] - m["delivered"] + m["lost_receivers"]


def test_paths_without_the_city_come_from_decisions(rec):
    s = analysis.summarize(rec, city=None)
    rec_no_city = dataclasses.replace(rec, metadata={**rec.metadata, "scenario_config": None}, _road_path=None)
    fallback = analysis.summarize(rec_no_city)
    for with_city, without in zip(s["police"], fallback["police"], strict=True):
        assert without["paths_cleared_from"] == "decisions"
        assert without["roads_cleared"] == with_city["roads_cleared"]
        assert without["paths_cleared"] <= with_city["decisions"]


# ---- plots and output -----------------------------------------------------------------------


@pytest.mark.slow
def test_plots_are_pngs(rec, tmp_path):
    paths = analysis.plot(rec, tmp_path / "plots")
    assert [p.name for p in paths] == ["score.png", "alpha.png", "messages.png", "decisions.png"]
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 10_000


@pytest.mark.slow
def test_main_json_prints_one_object(recorded, tmp_path, capsys):
    path, result = recorded
    assert analysis.main(path, as_json=True, plots=tmp_path / "p") == 0
    out = capsys.readouterr()
    s = json.loads(out.out)
    assert set(s) >= SUMMARY_KEYS and s["decisions"] == result.decisions
    assert [Path(p).name for p in s["plots"]] == ["score.png", "alpha.png", "messages.png", "decisions.png"]
    assert "partial" not in out.err


def test_main_prints_tables(recorded, capsys):
    assert analysis.main(recorded[0], as_json=False, plots=None) == 0
    out = capsys.readouterr().out
    for title in ("Police", "Final α", "Messages", "virtual_city"):
        assert title in out
    assert "partial recording" not in out


# ---- partial recordings ---------------------------------------------------------------------


def test_truncated_copy_is_partial(rec, recorded, tmp_path, capsys):
    data = recorded[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    head = analysis.load(cut)
    assert head.partial and not head.complete and head.end is None
    assert 0 < head.score.num_rows < rec.score.num_rows
    assert score_cycles(head) == list(range(1, head.score.num_rows + 1))
    assert head.decisions.num_rows < rec.decisions.num_rows
    assert head.metadata == rec.metadata
    s = analysis.summarize(head)
    assert s["partial"] and s["last_cycle"] == head.last_cycle < CYCLES
    assert analysis.main(cut, as_json=False, plots=None) == 0
    assert f"partial recording: read up to cycle {head.last_cycle}" in capsys.readouterr().out
    assert analysis.main(cut, as_json=True, plots=None) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["partial"] is True
    assert f"partial recording: read up to cycle {head.last_cycle}" in out.err


# ---- bad input ------------------------------------------------------------------------------


def test_a_cut_header_and_flipped_bytes_are_told_apart(recorded, tmp_path):
    """Both hold no record of ours; only one of them is a file cut short (it said so of both)."""
    data = recorded[0].read_bytes()
    cut, flipped = tmp_path / "cut.mcap", tmp_path / "flip.mcap"
    cut.write_bytes(data[:20])
    flipped.write_bytes(data[:8] + bytes(b ^ 0xFF for b in data[8:60]) + data[60:])
    with pytest.raises(RecordingError, match="its header is cut off"):
        analysis.load(cut)
    with pytest.raises(RecordingError, match=r"damaged before its first rescue_des record \(RecordLength"):
        analysis.load(flipped)
    middle = tmp_path / "part.mcap"
    for k in range(1, 10):  # cut anywhere, inside a chunk too (mcap's own EndOfFile): cut short
        middle.write_bytes(data[: len(data) * k // 10])
        assert "cut short" in analysis.load(middle).partial_reason, k


def _missing(tmp_path: Path) -> Path:
    return tmp_path / "nope.mcap"


def _empty(tmp_path: Path) -> Path:
    p = tmp_path / "empty.mcap"
    p.write_bytes(b"")
    return p


def _text(tmp_path: Path) -> Path:
    p = tmp_path / "notes.mcap"
    p.write_text("this is not a recording\n")
    return p


def _folder(tmp_path: Path) -> Path:
    p = tmp_path / "dir.mcap"
    p.mkdir()
    return p


def _header_only(tmp_path: Path) -> Path:
    p = tmp_path / "header.mcap"
    p.write_bytes(analysis.MCAP_MAGIC + b"\x01\x02")
    return p


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (_missing, "not found"),
        (_empty, "empty file"),
        (_text, "not an MCAP file"),
        (_folder, "is a folder"),
        (_header_only, "not a rescue_des recording"),
    ],
)
def test_bad_input_is_a_recording_error(tmp_path, make, words):
    path = make(tmp_path)
    with pytest.raises(RecordingError) as info:
        analysis.load(path)
    message = str(info.value)
    assert path.name in message and words in message and "expected" in message
    assert "\n" not in message
    with pytest.raises(RecordingError):
        analysis.main(path, as_json=True, plots=None)


def test_message_table_says_why_delivered_and_dropped_need_not_add_up(rec, recorded, capsys):
    voice = analysis.summarize(rec)["messages"]["voice"]
    assert voice["lost_receivers"] > 0 and voice["delivered"] + voice["dropped"] != voice["sent"]
    assert analysis.main(recorded[0], as_json=False, plots=None) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "delivered + dropped can differ from sent" in out


# ---- bad arguments --------------------------------------------------------------------------


@pytest.mark.slow
def test_summarize_and_plot_take_a_path_or_say_what_they_expect(rec, recorded, tmp_path):
    path = recorded[0]
    assert analysis.summarize(path) == analysis.summarize(str(path)) == analysis.summarize(rec)
    assert analysis.plot(str(path), tmp_path / "p")[0].name == "score.png"
    for call in (analysis.summarize, lambda r: analysis.plot(r, tmp_path / "q")):
        with pytest.raises(TypeError, match=r"expected a Recording \(from analysis.load\) or the path of a .mcap"):
            call(None)
        with pytest.raises(TypeError, match="got int"):
            call(3)
    with pytest.raises(TypeError, match=r"city: expected a City, PreparedCity or Paths .* got str"):
        analysis.summarize(rec, city="x")
    with pytest.raises(TypeError, match="out_dir: expected the path of a folder, got NoneType"):
        analysis.plot(rec, None)
    with pytest.raises(RecordingError, match=r"the city given has 14 roads, the recorded map \d+"):
        analysis.summarize(rec, city=make_tiny_city())


def test_plots_into_a_file_are_an_output_error(rec, recorded, tmp_path):
    for target in (recorded[0], recorded[0] / "sub"):
        with pytest.raises(OutputError) as info:
            analysis.plot(rec, target)
        message = str(info.value)
        assert str(target) in message and "expected a folder" in message and "\n" not in message


# ---- malformed payloads in a valid MCAP -----------------------------------------------------


def write_mcap(path: Path, messages: dict[str, list], metadata: dict[str, str] | None = None) -> Path:
    """An MCAP with the project's channels and schemas (as ``McapSink`` writes them), ``messages``
    (topic -> payloads, any JSON) and, unless None, ``metadata`` as the ``rescue_des`` record."""
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="test")
        channel = {}
        for topic in schemas.CHANNELS:
            sid = w.register_schema(schemas.schema_name(topic), SchemaEncoding.JSONSchema, schemas.schema_bytes(topic))
            channel[topic] = w.register_channel(topic, "json", sid)
        if metadata is not None:
            w.add_metadata("rescue_des", metadata)
        for topic, payloads in messages.items():
            for i, payload in enumerate(payloads):
                w.add_message(channel[topic], i, json.dumps(payload).encode(), i, sequence=i)
        w.add_metadata("rescue_des.end", {"complete": "true", "messages": "{}"})
        w.finish()
    return path


@pytest.fixture(scope="module")
def good(recorded):
    """The recorded run's metadata record and first messages per channel (all kinds of /events)."""
    content = read_mcap_content(recorded[0])
    events = list({e["kind"]: e for e in content.messages["/events"]}.values())
    messages = {t: m[:3] for t, m in content.messages.items() if t != "/events"}
    return content.metadata["rescue_des"], {**messages, "/events": events}


def test_a_file_written_by_the_helper_loads(good, tmp_path):
    meta, messages = good
    rec = analysis.load(write_mcap(tmp_path / "ok.mcap", messages, meta))
    assert (
        rec.decisions.num_rows == 3
        and rec.metadata == analysis.load(write_mcap(tmp_path / "m.mcap", {}, meta)).metadata
    )
    analysis.summarize(rec)
    # an /events kind this version does not know keeps its fields, whatever their types
    odd = {"kind": "FutureKind", "time": 1.0, "cycle": 1, "agent": "someone", "detail": [1]}
    rec = analysis.load(write_mcap(tmp_path / "odd.mcap", {"/events": [*messages["/events"], odd]}, meta))
    assert rec.events_of("FutureKind").column("agent").to_pylist() == ["someone"]


def _set(payload: dict, **changes) -> dict:
    out = {**payload, **changes}
    return {k: v for k, v in out.items() if v != "<drop>"}


BAD_MESSAGES = {
    "score is a list": (
        "/score",
        lambda m: [1, 2],
        ["/score message 1 is a JSON array ([1, 2]), expected a JSON object"],
    ),
    "police x, cycle null": (
        "/decision",
        lambda m: {"police": "x", "cycle": None},
        ["/decision message 1, field 'time': missing, expected a number", "cycle", "police_index"],
    ),
    "decision cycle null": (
        "/decision",
        lambda m: _set(m, cycle=None),
        ["/decision message 1, field 'cycle': null, expected an integer"],
    ),
    "cycle 1.5": (
        "/score",
        lambda m: _set(m, cycle=1.5),
        ["/score message 1, field 'cycle': got 1.5, expected an integer"],
    ),
    "score a string": (
        "/score",
        lambda m: _set(m, score="high"),
        ["/score message 1, field 'score': got \"high\", expected a number"],
    ),
    "alpha item": (
        "/decision",
        lambda m: _set(m, alpha=[0.5, 0.5, "x"]),
        ["/decision message 1, field 'alpha[2]': got \"x\", expected a number"],
    ),
    "police_index true": (
        "/decision",
        lambda m: _set(m, police_index=True),
        ["field 'police_index': got true, expected an integer"],
    ),
    "status a number": (
        "/messages",
        lambda m: _set(m, status=5),
        ["/messages message 1, field 'status': got 5, expected a string"],
    ),
    "channel missing": ("/messages", lambda m: _set(m, channel="<drop>"), ["field 'channel': missing"]),
    "cycle 2^64": ("/messages", lambda m: _set(m, cycle=2**64), ["field 'cycle'", "expected an integer (64-bit)"]),
    "road missing": (
        "/events",
        lambda m: {"kind": "RoadCleared", "time": 1.0, "cycle": 1, "agent": 3, "cleared_m2": 1.0, "remaining_m2": 0.0},
        ["/events message", "field 'road': missing, expected an integer"],
    ),
    "kind a number": (
        "/events",
        lambda m: {"kind": 7, "time": 1.0, "cycle": 1},
        ["field 'kind': got 7, expected a string"],
    ),
    "timestamp text": (
        "/log",
        lambda m: _set(m, timestamp="noon"),
        ["/log message 1, field 'timestamp': got \"noon\", expected an object"],
    ),
}


@pytest.mark.parametrize("case", list(BAD_MESSAGES))
def test_a_malformed_message_is_a_recording_error(good, tmp_path, case):
    meta, messages = good
    topic, make, needles = BAD_MESSAGES[case]
    mine = list(messages[topic])
    at = 1 if topic != "/events" else len(mine)
    mine[at:at] = [make(mine[0])]
    path = write_mcap(tmp_path / "bad.mcap", {**messages, topic: mine}, meta)
    with pytest.raises(RecordingError) as info:
        analysis.load(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message
    for needle in needles:
        assert needle in message, message
    with pytest.raises(RecordingError):
        analysis.main(path, as_json=True, plots=None)


def test_a_decision_only_file_without_metadata_says_which_field(tmp_path):
    path = write_mcap(tmp_path / "bare.mcap", {"/decision": [{"police": "x", "cycle": None}]})
    with pytest.raises(RecordingError, match=r"bare.mcap: /decision message 0, field 'time': missing.*cycle"):
        analysis.load(path)


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("cycles", "abc", "key 'cycles': got \"abc\", expected a whole number"),
        ("seed", "-3", "key 'seed': got \"-3\", expected a whole number"),
        ("police", "99999999", "key 'police': got \"99999999\", expected a number of police at most the"),
        ("cycle_seconds", "nan", "key 'cycle_seconds': got \"nan\", expected a number of seconds > 0"),
        ("scenario_json", "[1", "key 'scenario_json': got \"[1\", expected the scenario as a JSON object"),
    ],
)
def test_bad_metadata_is_a_recording_error(good, tmp_path, key, value, needle):
    meta, messages = good
    path = write_mcap(tmp_path / "meta.mcap", messages, {**meta, key: value})
    with pytest.raises(RecordingError) as info:
        analysis.load(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "metadata record 'rescue_des'" in message and needle in message, message


def test_the_cli_prints_a_malformed_message_as_one_line(good, cli, tmp_path):
    meta, messages = good
    path = write_mcap(tmp_path / "bad.mcap", {**messages, "/score": [[1, 2]]}, meta)
    assert_one_line_error(cli("analyze", str(path)), "bad.mcap", "/score message 0 is a JSON array", "expected")
    assert_one_line_error(cli("analyze", str(path), "--json"), "/score message 0")


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(__import__("os"), "mkfifo"), reason="needs named pipes")
def test_a_pipe_as_a_recording_is_refused_without_hanging(tmp_path):
    """In a child process with a timeout: before the check, opening the pipe blocked for ever."""
    import os
    import subprocess
    import sys

    os.mkfifo(tmp_path / "fifo.mcap")
    proc = subprocess.run(
        [sys.executable, "-m", "rescue_des", "analyze", "fifo.mcap"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert proc.returncode == 2 and "not a regular file" in proc.stderr and "Traceback" not in proc.stderr
