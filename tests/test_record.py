"""Recording sinks: Rerun entities and row counts, MCAP schemas and counts, reproducibility, truncation."""

from __future__ import annotations

import dataclasses
import json
import math
from collections import Counter, defaultdict
from pathlib import Path

import jsonschema
import numpy as np
import pyarrow as pa
import pytest
from conftest import make_tiny_city  # tests/ is on sys.path under pytest (rootdir conftest)
from mcap.reader import make_reader
from rerun.chunk import RrdReader

from rescue_des import events as ev
from rescue_des.city.prepared import prepare_city
from rescue_des.police.features import FEATURE_NAMES
from rescue_des.record import rerun_sink, schemas
from rescue_des.record.decoder import JsonDecoderFactory
from rescue_des.record.describe import describe
from rescue_des.record.mcap_read import read_mcap, read_mcap_content
from rescue_des.record.mcap_sink import McapSink
from rescue_des.record.rerun_sink import RerunSink
from rescue_des.record.sink import EPOCH_NS, MultiSink, RecordingSink, make_meta, recording_id
from rescue_des.world import KIND_NAMES, POLICE_FORCE
from tests.synthetic import human_kinds, synthetic_events, synthetic_meta

CYCLES = 24
NARRATIVE = {"Earthquake", "Aftershock", "Ignition", "ScriptFired", "HumanDied"}
SCORE_ENTITIES = (
    "legacy",
    "rsl21",
    "humans_alive",
    "civilians_alive",
    "hp_ratio",
    "building_ratio",
    "burning",
    "burnt",
    "blocked_roads",
)


@pytest.fixture(scope="module")
def prepared():
    return prepare_city(make_tiny_city(), free_police=1, seed=0)


@pytest.fixture(scope="module")
def stream(prepared):
    return list(synthetic_events(prepared, cycles=CYCLES, seed=3, decide_every=3))


def record(
    prepared, events, directory: Path, complete: bool = True, rerun_kwargs: dict | None = None, **mcap_kwargs
) -> tuple[Path, Path]:
    kind = human_kinds(prepared)
    police = np.flatnonzero(kind == POLICE_FORCE)
    rrd, mcap = directory / "run.rrd", directory / "run.mcap"
    sink = MultiSink([RerunSink(rrd, **(rerun_kwargs or {})), McapSink(mcap, **mcap_kwargs)])
    sink.start(synthetic_meta("tiny", 3, CYCLES), prepared, kind, police)
    for e in events:
        sink(e)
    sink.close(complete)
    return rrd, mcap


@pytest.fixture(scope="module")
def files(prepared, stream, tmp_path_factory):
    return record(prepared, stream, tmp_path_factory.mktemp("rec"))


def rrd_table(path: Path) -> dict[tuple[str, bool], dict[str, list]]:
    """(entity, static) -> column -> values in logging order (rows of every chunk, by row id)."""
    rows: dict[tuple[str, bool], list[tuple[bytes, dict]]] = defaultdict(list)
    for chunk in RrdReader(path).stream():
        record = chunk.to_record_batch()
        batch = {name: _plain(record.column(name)) for name in record.schema.names}
        ids = batch.pop("rerun.controls.RowId")
        for i, row_id in enumerate(ids):
            rows[(chunk.entity_path.lstrip("/"), chunk.is_static)].append((row_id, {k: v[i] for k, v in batch.items()}))
    out: dict[tuple[str, bool], dict[str, list]] = {}
    for key, items in rows.items():
        items.sort(key=lambda x: x[0])
        cols: dict[str, list] = defaultdict(list)
        for _, row in items:
            for k, v in row.items():
                if v is not None:
                    cols[k].append(v)
        out[key] = dict(cols)
    return out


def chunk_contents(path: Path, blueprint: bool = False) -> list[str]:
    """Every chunk's entity, timelines and data, without row/chunk ids (TUIDs carry a wall clock)."""
    reader = RrdReader(path)
    store = reader.blueprints()[0] if blueprint else None
    out = []
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        data = {name: _plain(batch.column(name)) for name in batch.schema.names if name != "rerun.controls.RowId"}
        out.append(
            json.dumps([chunk.entity_path, chunk.is_static, data], default=str, sort_keys=True, ensure_ascii=False)
        )
    return sorted(out)


def _plain(column: pa.Array) -> list:
    if pa.types.is_timestamp(column.type) or pa.types.is_duration(column.type):
        column = column.cast(pa.int64())
    return column.to_pylist()


def by_kind(events) -> Counter:
    return Counter(e.kind for e in events)


# ---- protocol ------------------------------------------------------------------------------


def test_sinks_follow_the_protocol(tmp_path):
    for sink in (RerunSink(tmp_path / "a.rrd"), McapSink(tmp_path / "a.mcap"), MultiSink([])):
        assert isinstance(sink, RecordingSink)


def test_event_before_start_is_an_error(tmp_path, stream):
    for sink in (RerunSink(tmp_path / "a.rrd"), McapSink(tmp_path / "a.mcap")):
        with pytest.raises(RuntimeError, match="before start"):
            sink(stream[0])


def test_meta_from_a_scenario_and_a_stable_recording_id():
    from rescue_des.scenario import default_scenario

    meta = make_meta(default_scenario(), seed=7)
    assert meta["seed"] == 7 and meta["cycles"] == default_scenario().run.cycles
    json.dumps(meta)  # JSON-ready
    assert recording_id(meta) == recording_id(dict(meta))
    assert recording_id(meta) != recording_id({**meta, "seed": 8})


# ---- Rerun ---------------------------------------------------------------------------------


def test_rrd_static_city(files, prepared):
    table = rrd_table(files[0])
    city = prepared.city
    roads = table[("city/roads", True)]
    assert len(roads["LineStrips2D:strips"][0]) == city.n_roads
    assert np.allclose(roads["LineStrips2D:radii"][0], city.road_width / 2)
    assert len(table[("city/partitions", True)]["LineStrips2D:colors"][0]) == city.n_roads
    buildings = table[("city/buildings", True)]
    assert len(buildings["LineStrips2D:strips"][0]) == city.n_buildings
    assert "LineStrips2D:colors" not in buildings  # a static colour would hide the temporal ones
    refuges = table[("city/refuges", True)]
    assert len(refuges["LineStrips2D:labels"][0]) == len(city.refuges)
    labels = table[("agents/police_force", True)]["Points2D:labels"][0]
    assert labels == ["PF 0", "PF 1"]


def test_rrd_temporal_rows(files, stream, prepared):
    table = rrd_table(files[0])
    counts = by_kind(stream)
    n_states = counts["CycleState"]
    states = [e for e in stream if isinstance(e, ev.CycleState)]

    # buildings and blockades get a row when they change (the first state, then each change)
    def changes(arrays):
        return [k for k, a in enumerate(arrays) if k == 0 or not np.array_equal(a, arrays[k - 1])]

    fier_changes = changes([np.asarray(e.fieryness) for e in states])
    colours = table[("city/buildings", False)]["LineStrips2D:colors"]
    assert 1 < len(colours) == len(fier_changes) <= n_states
    assert all(len(row) == prepared.city.n_buildings for row in colours)
    block_changes = changes([np.asarray(e.block_width, np.float32) for e in states])
    blockades = table[("city/blockades", False)]
    assert 1 < len(blockades["LineStrips2D:radii"]) == len(block_changes)
    for row, colours, k in zip(
        blockades["LineStrips2D:radii"], blockades["LineStrips2D:colors"], block_changes, strict=True
    ):
        block = states[k].block_width
        assert np.allclose(row, np.maximum(block / 2, 0.2))  # radius follows the block width
        alpha = np.asarray(colours, np.uint32) & 0xFF
        assert np.array_equal(alpha > 0, block > 0)  # roads without debris are transparent

    kind = human_kinds(prepared)
    for k, name in enumerate(KIND_NAMES):
        positions = table[(f"agents/{name}", False)]["Points2D:positions"]
        assert len(positions) == n_states
        assert np.allclose(positions[-1], states[-1].human_xy[kind == k])

    for name in SCORE_ENTITIES:
        assert len(table[(f"score/{name}", False)]["Scalars:scalars"]) == counts["ScoreSample"]
    legacy = [row[0] for row in table[("score/legacy", False)]["Scalars:scalars"]]
    assert legacy == pytest.approx([e.score for e in stream if isinstance(e, ev.ScoreSample)])

    for i in range(2):
        decisions = [e for e in stream if isinstance(e, ev.Decision) and e.police_index == i]
        updates = [e for e in stream if isinstance(e, ev.CoefficientUpdate) and e.police_index == i]
        assert decisions and updates
        alphas = table[(f"police/{i}/alpha", False)]["Scalars:scalars"]
        assert len(alphas) == len(decisions) + len(updates)
        assert all(len(row) == len(FEATURE_NAMES) for row in alphas)  # one series per feature
        expected = sorted([(e.time, 0, e.alpha) for e in decisions] + [(e.time, 1, e.alpha_after) for e in updates])
        assert np.allclose(alphas, [a for _, _, a in expected])
        assert table[(f"police/{i}/alpha", True)]["SeriesLines:names"] == [list(FEATURE_NAMES)]
        targets = table[(f"police/{i}/target", False)]["LineStrips2D:strips"]
        assert len(targets) == len(decisions)
        assert len(targets[-1]) == len(prepared.paths.members(decisions[-1].chosen_path))
        texts = table[(f"decisions/{i}", False)]["TextLog:text"]
        assert len(texts) == len(decisions) + len(updates)
        assert any(f"path {decisions[0].chosen_path}" in t[0] for t in texts)
    log = table[("log", False)]["TextLog:text"]
    assert len(log) == sum(counts[k] for k in NARRATIVE)


def test_rrd_timelines_and_ids(files):
    reader = RrdReader(files[0])
    (recording,) = reader.recordings()
    assert recording.application_id == "rescue_des"
    assert recording.recording_id == recording_id(synthetic_meta("tiny", 3, CYCLES))
    assert len(reader.blueprints()) == 1
    for chunk in reader.stream():
        if not chunk.is_static:
            assert sorted(chunk.timeline_names) == ["cycle", "sim_time"]  # no log_time / log_tick
    table = rrd_table(files[0])
    assert table[("__properties", True)]["RecordingInfo:start_time"] == [[EPOCH_NS]]
    assert table[("__properties/outcome", True)]["complete"] == [[True]]


def test_rrd_same_run_same_chunks(prepared, stream, files, tmp_path):
    again, _ = record(prepared, stream, tmp_path)
    first = chunk_contents(files[0])
    assert first == chunk_contents(again)
    assert len(first) > 50


def temporal_chunks(path: Path) -> Counter:
    """Temporal chunks per entity: what `rerun rrd stats` weighs against one chunk per entity (each is < 2 MiB)."""
    return Counter(chunk.entity_path for chunk in RrdReader(path).stream() if not chunk.is_static)


def test_rrd_one_chunk_per_entity(files):
    chunks = temporal_chunks(files[0])
    assert {"/city/buildings", "/agents/civilian", "/police/0/alpha", "/score/legacy", "/log"} <= set(chunks)
    assert set(chunks.values()) == {1}


def test_rrd_flushed_run_is_written_again_compact(prepared, stream, files, tmp_path):
    """Flushed every cycle (24 chunks per entity in the stream), the closed file has one each."""
    rrd, _ = record(prepared, stream, tmp_path, rerun_kwargs={"flush_seconds": 0.0})
    assert set(temporal_chunks(rrd).values()) == {1}
    assert chunk_contents(rrd) == chunk_contents(files[0])  # the same chunks as the file never flushed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap", "run.rrd"]  # the compact copy replaced it


def test_rrd_entity_over_chunk_bytes_is_cut(prepared, stream, files, tmp_path, monkeypatch):
    """Rows over CHUNK_BYTES (a big city's colours for a whole run: tens of MiB) go in chunks of about it."""
    monkeypatch.setattr(rerun_sink, "CHUNK_BYTES", 1)  # every row is over: a chunk each
    rrd, _ = record(prepared, stream, tmp_path)
    table = rrd_table(rrd)
    assert table == rrd_table(files[0])
    rows = {f"/{e}": len(cols["cycle"]) for (e, static), cols in table.items() if not static}
    assert temporal_chunks(rrd) == rows


def test_rrd_blueprint_has_the_views(files):
    text = "\n".join(chunk_contents(files[0], blueprint=True))
    for needle in ("City", "Score", "α PF 0", "α PF 1", "Events", "Decisions", "/police/1/target", "/city/**"):
        assert needle in text


# ---- MCAP ----------------------------------------------------------------------------------


def test_mcap_schemas_are_valid_and_name_every_field():
    for topic in schemas.CHANNELS:
        jsonschema.Draft202012Validator.check_schema(json.loads(schemas.schema_bytes(topic)))
    assert schemas.schema_name("/log") == "foxglove.Log"
    own = {"Decision": schemas.DECISION, "CoefficientUpdate": schemas.COEFFICIENTS, "ScoreSample": schemas.SCORE}
    own |= {"Message": schemas.MESSAGE} | {k: v for k, v in schemas.EVENT_KINDS.items() if k != "CycleSummary"}
    classes = {c.__name__: c for c in vars(ev).values() if isinstance(c, type) and issubclass(c, ev.Event)}
    for kind, schema in own.items():
        fields = {"kind"} | {f.name for f in dataclasses.fields(classes[kind])}
        assert set(schema["properties"]) == fields, kind
        assert set(schema["required"]) == fields, kind
    recorded = {"Decision", "CoefficientUpdate", "ScoreSample", "Message", *schemas.EVENT_KINDS, "CycleState"}
    assert set(classes) - {"Event"} <= recorded  # a new event kind needs a schema


def test_mcap_messages_match_their_schemas(files, stream):
    content = read_mcap_content(files[1])
    assert not content.partial
    assert set(content.messages) == set(schemas.CHANNELS)
    assert content.schema_names == {t: schemas.schema_name(t) for t in schemas.CHANNELS}
    for topic, messages in content.messages.items():
        validator = jsonschema.Draft202012Validator(content.schemas[topic])
        for m in messages:
            validator.validate(m)
    counts = by_kind(stream)
    n = {t: len(m) for t, m in content.messages.items()}
    assert n["/decision"] == counts["Decision"]
    assert n["/coefficients"] == counts["CoefficientUpdate"]
    assert n["/score"] == counts["ScoreSample"]
    assert n["/messages"] == counts["Message"]
    own = {"Decision", "CoefficientUpdate", "ScoreSample", "Message"}
    assert n["/events"] == sum(v for k, v in counts.items() if k not in own)
    assert n["/log"] == sum(1 for e in stream if describe(e) is not None)
    kinds = Counter(m["kind"] for m in content.messages["/events"])
    assert kinds["CycleSummary"] == counts["CycleState"]
    assert kinds["RoadCleared"] == counts["RoadCleared"] > 0
    first = next(e for e in stream if isinstance(e, ev.Decision))
    assert content.messages["/decision"][0] == json.loads(json.dumps(first.to_dict()))


def test_mcap_times_metadata_and_decoder(files, stream):
    content = read_mcap_content(files[1])
    meta = content.metadata["rescue_des"]
    assert (meta["scenario"], meta["seed"], meta["cycles"]) == ("tiny", "3", str(CYCLES))
    assert meta["version"] and json.loads(meta["scenario_json"])["name"] == "tiny"
    assert content.metadata["rescue_des.end"]["complete"] == "true"
    scores = [e for e in stream if isinstance(e, ev.ScoreSample)]
    assert content.log_times["/score"] == [EPOCH_NS + round(e.time * 1e9) for e in scores]
    with open(files[1], "rb") as f:
        reader = make_reader(f, decoder_factories=[JsonDecoderFactory()])
        assert reader.get_summary().statistics.message_count == sum(len(m) for m in content.messages.values())
        assert {c.compression for c in reader.get_summary().chunk_indexes} == {"zstd"}
        decoded = [(ch.topic, msg.log_time, obj) for _, ch, msg, obj in reader.iter_decoded_messages(topics=["/log"])]
    assert [obj for _, _, obj in decoded] == content.messages["/log"]
    first = decoded[0][2]
    assert first["timestamp"]["sec"] * 1_000_000_000 + first["timestamp"]["nsec"] == decoded[0][1]


def test_mcap_same_run_same_bytes(prepared, stream, files, tmp_path):
    _, again = record(prepared, stream, tmp_path)
    assert read_mcap(files[1]) == read_mcap(again)
    assert files[1].read_bytes() == again.read_bytes()


def test_mcap_non_finite_numbers_become_null(prepared, tmp_path):
    d = ev.Decision(
        60.0, 1, agent=3, police_index=0, chosen_path=0, value=math.inf, alpha=(1.0,) * 8,
        candidates=(0,), features=((math.nan,) + (1.0,) * 7,), values=(math.inf,), reason="x",
    )  # fmt: skip
    sink = McapSink(tmp_path / "x.mcap")
    sink.start(synthetic_meta(), prepared, human_kinds(prepared), np.array([3, 4]))
    sink(d)
    sink.close(True)
    (msg,) = read_mcap(tmp_path / "x.mcap")[0]["/decision"]
    assert msg["value"] is None and msg["features"][0][0] is None
    jsonschema.validate(msg, schemas.DECISION)


def test_truncated_mcap_reads_a_prefix(prepared, tmp_path):
    events = list(synthetic_events(prepared, cycles=120, seed=1))
    _, path = record(prepared, events, tmp_path, chunk_size=8 * 1024)
    full, partial = read_mcap(path)
    assert not partial
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    head, partial = read_mcap(cut)
    assert partial
    assert 0 < sum(map(len, head.values())) < sum(map(len, full.values()))
    for topic, messages in head.items():
        assert messages == full[topic][: len(messages)]
    assert len(head["/score"]) > 10


@pytest.mark.parametrize("flush_seconds", [5.0, 0.0])  # the .rrd sent once at close, or written again there
def test_incomplete_run_is_marked(prepared, stream, tmp_path, flush_seconds):
    rrd, mcap = record(
        prepared, stream[: len(stream) // 2], tmp_path, complete=False, rerun_kwargs={"flush_seconds": flush_seconds}
    )
    assert read_mcap_content(mcap).metadata["rescue_des.end"]["complete"] == "false"
    table = rrd_table(rrd)
    assert table[("__properties/outcome", True)]["complete"] == [[False]]
    assert "stopped" in table[("log", False)]["TextLog:text"][-1][0]


KILLED_WRITER = """
import sys, time
import numpy as np
sys.path.insert(0, {tests!r})
from conftest import make_tiny_city
from rescue_des.city.prepared import prepare_city
from rescue_des.record.mcap_sink import McapSink
from rescue_des.record import rerun_sink
from rescue_des.record.rerun_sink import RerunSink
from rescue_des.record.sink import MultiSink
from synthetic import human_kinds, synthetic_events, synthetic_meta
prepared = prepare_city(make_tiny_city(), free_police=1, seed=0)
kind = human_kinds(prepared)
sink = MultiSink([McapSink({mcap!r}, flush_cycles=5), RerunSink({rrd!r}, flush_seconds=0.0)])
sink.start(synthetic_meta("tiny", 0, 1000), prepared, kind, np.flatnonzero(kind == 2))
for e in synthetic_events(prepared, cycles=1000, seed=0):
    sink(e)
    if e.kind == "ScoreSample" and e.cycle == 60:
        time.sleep(1.0)  # let Rerun's writer thread reach the disk
        print("cycle 60", flush=True)
        time.sleep(60)
"""


@pytest.mark.slow
def test_killed_run_leaves_readable_files(tmp_path):
    """SIGKILL mid-run: the MCAP reads back to its last flushed chunk, the .rrd to its last flush."""
    import signal
    import subprocess
    import sys
    import warnings

    mcap, rrd = tmp_path / "killed.mcap", tmp_path / "killed.rrd"
    code = KILLED_WRITER.format(tests=str(Path(__file__).parent), mcap=str(mcap), rrd=str(rrd))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "cycle 60"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    messages, partial = read_mcap(mcap)
    assert partial
    assert 55 <= len(messages["/score"]) <= 61  # flushed every 5 cycles: at most 5 cycles lost
    for topic, items in messages.items():
        validator = jsonschema.Draft202012Validator(schemas.CHANNELS[topic])
        for m in items:
            validator.validate(m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "RRD file has no footer": expected after a kill
        table = rrd_table(rrd)
    assert 55 <= len(table[("score/legacy", False)]["Scalars:scalars"]) <= 61  # flushed every cycle


def test_a_sink_that_first_fails_at_close_is_an_error():
    """A disk that fills while a sink writes its footer leaves a file without its end marker:
    ``close`` must say so (it swallowed that error once), and still close the other sinks."""
    import errno

    from rescue_des.errors import RecordingError

    closed = []

    class Footer:
        path = "footer.mcap"

        def close(self, complete):
            raise OSError(errno.ENOSPC, "No space left on device")

    class Fine:
        def close(self, complete):
            closed.append(complete)

    with pytest.raises(RecordingError, match=r"footer\.mcap.*No space left"):
        MultiSink([Footer(), Fine()]).close(True)
    assert closed == [True]


def _decision(candidates, features, values, chosen, alpha=(1.0,) * 8):
    return ev.Decision(
        1.0, 1, agent=80, police_index=0, chosen_path=chosen, value=values[list(candidates).index(chosen)],
        alpha=alpha, candidates=candidates, features=features, values=values, reason="known_blocked",
    )  # fmt: skip


def test_a_decisions_text_says_what_it_turned_on():
    """The margin over the best other candidate and the features that made it, largest first."""
    from rescue_des.record.describe import describe_decision, why_over_runner_up

    near, far_requested = (9, 0, 0, 0, 0, 0, 0, 0), (7, 0, 0, 0, 0, 0, 0, 7.5)
    d = _decision((7, 4, 9), (far_requested, near, (8,) + (0,) * 7), (14.5, 9.0, 8.0), chosen=7)
    assert why_over_runner_up(d) == "over path 4 by +5.5: requests +7.5, self_distance -2"
    assert "  over path 4 by +5.5" in describe_decision(d)
    assert why_over_runner_up(_decision((7,), (near,), (9.0,), chosen=7)) is None  # nothing to choose between
    tie = _decision((3, 8), (near, near), (9.0, 9.0), chosen=3)
    assert why_over_runner_up(tie) == "over path 8 by +0: a tie, taken by path order"
