"""Scenario files (TOML) validated into frozen pydantic models with a default for everything.

The smallest scenario names only a map; every other section may be left out. Unknown keys
are errors (a typo must not silently fall back to a default). Paths in ``[map]`` are relative
to the scenario file. The embedded default is ``Scenario()`` itself: the generated Virtual
City-like map with the papers' population; ``scenarios/virtual_city.toml`` spells it out.
"""

from __future__ import annotations

import hashlib
import json
import numbers
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

from rescue_des.errors import ScenarioError, read_input

DEFAULT_NAME = "virtual_city"

#: bounds of every count a user gives (file or command line): past them a run would overflow the
#: recordings' int64 nanosecond times (cycles × cycle_seconds) or take days, so they are errors
MAX_CYCLES = 100_000
MAX_CYCLE_SECONDS = 3600.0
#: agents act one second after each cycle's physics (``AgentView.until_next_cycle``), so a
#: cycle must be longer than that second; below two seconds the run would also overshoot its end
MIN_CYCLE_SECONDS = 2.0
#: expected new fires per cycle: RCRS's ignition models ask for a few; past this a run is a firestorm
#: in its first cycle (and numpy's Poisson draw fails near 1e19)
MAX_IGNITION_RATE = 1000.0
MAX_SEED = 2**63 - 1
MAX_AGENTS = 5_000
MAX_CIVILIANS = 50_000


def _whole_number(value: Any) -> Any:
    """A count in a file is an integer, as on the command line and in the Python API: ``3.0``,
    ``true`` or ``"3"`` is refused, not read as 3 (or 1)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise PydanticCustomError("whole_number", "expected a whole number (an integer such as 3)")
    return value


Whole = Annotated[int, BeforeValidator(_whole_number)]
NonNeg = Annotated[Whole, Field(ge=0)]
Seed = Annotated[Whole, Field(ge=0, le=MAX_SEED)]
Agents = Annotated[Whole, Field(ge=0, le=MAX_AGENTS)]
Prob = Annotated[float, Field(ge=0.0, le=1.0)]


class _Section(BaseModel):
    # every number finite: an inf or NaN rate, width or centre is a mistake, never a setting
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class GenerateSection(_Section):
    """Size of a generated city; used when ``format = "generated"``."""

    buildings: Annotated[Whole, Field(ge=50, le=50_000)] = Field(1300, description="Buildings in the generated city.")
    seed: Seed = Field(2006, description="The city's own seed: the map stays the same across run seeds.")


class MapSection(_Section):
    format: Literal["generated", "legacy", "gml"] = Field(
        "generated",
        description="Where the city comes from: generated, a legacy binary map folder, or a GML map folder.",
    )
    path: str | None = Field(
        None,
        description="Folder of a legacy or GML map (required for those formats), relative to the scenario file, else searched on the map search path.",
    )
    generate: GenerateSection = Field(GenerateSection(), description="Size and seed of a generated city.")
    use_map_blockades: bool = Field(
        True,
        description="A legacy map's blockades.lst gives the starting blockades instead of the earthquake's debris.",
    )
    use_map_aftershocks: bool = Field(True, description="A GML scenario.xml's aftershocks strike at their cycles.")

    @model_validator(mode="after")
    def _path_needed(self) -> MapSection:
        if self.format != "generated" and not self.path:
            raise ValueError(f"map.path is required for format {self.format!r}")
        if self.format == "generated" and self.path:  # the default format would silently ignore the map
            raise ValueError(
                f"map.path {self.path!r} is given but map.format is 'generated'; set format to 'legacy' or 'gml'"
            )
        return self


class KeepSection(_Section):
    """On a map with population files (``gisini.txt``, ``scenario.xml``): keep only the first N of
    a kind, in the file's order (an experiment with fewer agents than the map lists). None keeps all."""

    civilians: NonNeg | None = Field(None, description="Civilians kept (unset: all).")
    fire_brigades: NonNeg | None = Field(None, description="Fire brigades kept (unset: all).")
    police_forces: NonNeg | None = Field(None, description="Police forces kept (unset: all).")
    ambulance_teams: NonNeg | None = Field(None, description="Ambulance teams kept (unset: all).")
    fire_points: NonNeg | None = Field(None, description="Fire points kept (unset: all).")


class PopulationSection(_Section):
    """Who starts where when the map has no population files of its own (generated maps);
    ``keep`` thins the population a map brings."""

    civilians: Annotated[Whole, Field(ge=0, le=MAX_CIVILIANS)] = Field(
        70, description="Civilians placed (generated maps)."
    )
    fire_brigades: Agents = Field(10, description="Fire brigades placed (generated maps).")
    police_forces: Agents = Field(10, description="Police forces placed (generated maps).")
    ambulance_teams: Agents = Field(8, description="Ambulance teams placed (generated maps).")
    refuges: Agents = Field(4, description="Refuges placed (generated maps).")
    fire_points: Agents = Field(5, description="Buildings set on fire at the start (generated maps).")
    seed: Seed | None = Field(
        None,
        description="Place the population with its own seed: the same streets, other people (on a map with files: the same numbers of each kind, placed anew).",
    )
    keep: KeepSection = Field(
        KeepSection(), description="On a map with population files: keep only the first N of a kind."
    )


class RunSection(_Section):
    seed: Seed = Field(1, description="Run seed: the disaster, the agents' draws, the messages' fates.")
    cycles: Annotated[Whole, Field(ge=1, le=MAX_CYCLES)] = Field(300, description="Cycles the run lasts.")
    cycle_seconds: Annotated[float, Field(ge=MIN_CYCLE_SECONDS, le=MAX_CYCLE_SECONDS)] = Field(
        60.0, description="Simulated seconds per cycle (agents act one second after each cycle's physics)."
    )
    agents_start_cycle: Annotated[Whole, Field(ge=0, le=MAX_CYCLES)] = Field(
        3, description="Cycle at which the agents start to act (RCRS `kernel.agents.ignoreuntil`)."
    )


class DisasterSection(_Section):
    intensity: Annotated[float, Field(ge=0.0, le=3.0)] = Field(
        1.0, description="Earthquake intensity: scales damage and debris; 0 = no earthquake."
    )
    random_ignition_rate: Annotated[float, Field(ge=0.0, le=MAX_IGNITION_RATE)] = Field(
        0.0, description="Expected new fires per cycle, at random buildings."
    )
    passage_width: Annotated[float, Field(gt=0.0)] = Field(
        3.0, description="Metres of free width a vehicle needs to pass (a road with no debris always passes)."
    )
    # "lanes": RCRS legacy traffic's rule, a road passes while one of its lanes is free (maps
    # from legacy road.bin, which records lanes; hazards.collapse.passable)
    passage: Literal["width", "lanes"] = Field(
        "width",
        description="When a blocked road passes: by its free width, or while one of its lanes is free (RCRS legacy traffic; legacy maps only).",
    )
    civilians_only_score: bool = Field(
        False, description="The legacy score counts civilians alone (as RCRS `LegacyScoreFunction`), not all humans."
    )
    # false: the earthquake and aftershocks break buildings but lay no debris on the roads (the
    # same draws are made, so the runs stay paired with the others): every road passes, which
    # bounds what any clearing order could win (the landscape's "no debris" row)
    debris: bool = Field(True, description="False: buildings break but no debris falls on the roads.")


class FireSection(_Section):
    """Knobs of the fire model a scenario may set (the rest are RCRS figures in ``FireParams``)."""

    # share of a building's energy lost to the air per cycle; unset: calibrated for the map's kind
    # (hazards/fire.py: 0.075 on maps from files, 0.07 on generated cities)
    air_loss: Annotated[float, Field(gt=0.0, lt=1.0)] | None = Field(
        None,
        description="Share of a building's energy lost to the air per cycle (unset: 0.075 on maps from files, 0.07 on generated cities).",
    )


class FireBrigadesSection(_Section):
    """How fire brigades pick a fire (``agents/fire_brigade.py``): "nearest" known burning
    building (the RCRS sample brigade's rule, and the default), "least_fiery" (the earliest
    stage first: heating before burning before inferno, nearest among those; each stage counts
    as ``least_fiery_stage_m`` metres farther), or "dangerous" (most fuel, weighted by nearness)."""

    target: Literal["nearest", "least_fiery", "dangerous"] = Field(
        "nearest", description="Which known fire a brigade goes to: nearest, least fiery stage first, or most fuel."
    )
    least_fiery_stage_m: Annotated[float, Field(ge=0)] = Field(
        400.0, description="least_fiery: metres each fire stage counts as farther."
    )


class VoiceSection(_Section):
    range_m: Annotated[float, Field(gt=0)] = Field(30.0, description="Metres a shout carries.")
    messages_per_cycle: NonNeg = Field(1, description="Voice messages each agent may send per cycle.")
    message_bytes: Annotated[Whole, Field(gt=0)] = Field(256, description="Largest voice message; longer ones are cut.")
    dropout: Prob = Field(0.1, description="Chance that a listener in range misses a message.")
    delay_cycles: Annotated[float, Field(gt=0)] = Field(1.0, description="Cycles until a message arrives.")


class RadioSection(_Section):
    budget_bytes: NonNeg = Field(
        4000, description="Radio bytes all agents share per cycle; past it a message is refused."
    )
    failure: Prob = Field(0.0, description="Chance that a radio message is lost as it is sent.")
    dropout: Prob = Field(0.0, description="Chance that a receiver misses a radio message.")
    delay_cycles: Annotated[float, Field(gt=0)] = Field(1.0, description="Cycles until a message arrives.")


class PerceptionSection(_Section):
    """What an agent sees from where it stands (docs/model.md, Agents)."""

    range_m: Annotated[float, Field(gt=0)] = Field(
        30.0, description="Metres within which an agent sees roads, buildings and people (RCRS line of sight)."
    )
    # a fire shows from this far per cycle since it started (smoke rises): RCRS legacy perception
    # ``perception.standard.far-fire-distance`` (10000 mm); 0 = fires are seen only within range_m
    far_fire_m_per_cycle: Annotated[float, Field(ge=0)] = Field(
        10.0, description="A fire shows from this many metres farther per cycle it burns; 0: only within range_m."
    )


class MovementSection(_Section):
    """How fast people move along the roads, in metres per minute (one cycle of 60 s).

    The defaults are RCRS's traffic3 simulator (today's kernel): rescue agents 0.7 m/s, civilians
    0.2 m/s, so 40 and 12 m per minute. The papers' 2006 kernel ran the legacy (Morimoto) traffic
    simulator, whose cars drove at most 20 km/h (333 m per minute) and civilians walked 3 km/h
    (50 m): see docs/calibration.md for what that does to the papers' map."""

    agent_m_per_min: Annotated[float, Field(gt=0, le=100_000)] = Field(
        40.0, description="Rescue agents' speed along the roads, metres per minute."
    )
    civilian_m_per_min: Annotated[float, Field(gt=0, le=100_000)] = Field(
        12.0, description="Civilians' walking speed, metres per minute."
    )


class CommsSection(_Section):
    voice: VoiceSection = Field(VoiceSection(), description="Shouts: heard by agents near the speaker.")
    radio: RadioSection = Field(RadioSection(), description="Radio: heard by every agent, on a shared byte budget.")


def _police_method_schema(schema: dict) -> None:
    from rescue_des.police.registry import method_schema

    schema.update(method_schema())


class PoliceSection(_Section):
    coefficients: str = Field(
        "uniform",
        description="The police's α: fixed (uniform, expert), learnt (belbic, prl), none (they stand still), "
        "or a plug-in learner: package.module:Class, path/to/file.py:Class (relative to the current folder) "
        "or an installed rescue_des.learners name, imported when a run starts.",
        json_schema_extra=_police_method_schema,
    )
    free_police: NonNeg = Field(2, description="Police that roam the whole map instead of a partition of their own.")
    # m² of blockade cleared per cycle per police; unset: RCRS's 10 on maps from files, the
    # generated city's calibrated 20 (hazards/collapse.py)
    clear_rate: Annotated[float, Field(gt=0)] | None = Field(
        None,
        description="m² of blockade a police clears per cycle (unset: 10 on maps from files, 20 on generated cities).",
    )
    clear_distance: Annotated[float, Field(ge=0)] = Field(
        10.0, description="Metres within which a police clears the roads of its target path."
    )
    policy: Literal["greedy", "epsilon_greedy"] = Field(
        "greedy", description="Choose the path of highest value, or (epsilon_greedy) now and then one at random."
    )
    epsilon: Prob = Field(0.1, description="epsilon_greedy: chance of a random path.")
    gamma: Annotated[float, Field(gt=0)] = Field(0.05, description="PRL learning rate γ.")
    # what the police decide on: their belief (what they saw and were told), or the world's true
    # state ("truth": the landscape's clairvoyant reference row, what knowing everything is worth)
    knowledge: Literal["belief", "truth"] = Field(
        "belief", description="What the police decide on: what they saw and were told, or the world's true state."
    )

    @field_validator("coefficients")
    @classmethod
    def _police_method(cls, value: str) -> str:
        from rescue_des.police.registry import check_scenario_method  # the one list of police methods

        return check_scenario_method(value)


class RecordingSection(_Section):
    rerun: bool = Field(True, description="Write a Rerun recording (.rrd).")
    mcap: bool = Field(True, description="Write an MCAP recording (.mcap).")
    directory: str = Field("recordings", description="Folder of the recordings, relative to the current folder.")


ScriptAction = Literal["ignite", "aftershock", "block", "channel_down", "channel_up", "set"]


class ScriptEntry(_Section):
    """One timed action of a scripted scenario; give ``cycle`` or ``at`` (simulated seconds)."""

    action: ScriptAction = Field(description="What happens.")
    cycle: NonNeg | None = Field(None, description="The cycle it happens at (or give at).")
    at: Annotated[float, Field(ge=0)] | None = Field(
        None, description="The simulated second it happens at (or give cycle)."
    )
    buildings: list[NonNeg] = Field([], description="ignite: building indices.")
    roads: list[NonNeg] = Field([], description="block: road indices.")
    width: Annotated[float, Field(ge=0)] | None = Field(
        None, description="block: block width in metres (unset: the road's width)."
    )
    intensity: Annotated[float, Field(ge=0, le=3)] | None = Field(None, description="aftershock: its intensity.")
    center: tuple[float, float] | None = Field(
        None, description="aftershock: centre of its area, metres (unset: the map's centre)."
    )
    radius: Annotated[float, Field(gt=0)] | None = Field(
        None, description="aftershock: radius of its area, metres (unset: the whole map)."
    )
    channel: Literal["voice", "radio"] | None = Field(None, description="channel_down, channel_up: which channel.")
    key: str | None = Field(None, description="set: the dotted scenario key, e.g. police.clear_rate.")
    value: float | int | bool | str | None = Field(None, description="set: its new value.")

    @model_validator(mode="after")
    def _consistent(self) -> ScriptEntry:
        if (self.cycle is None) == (self.at is None):
            raise ValueError("give exactly one of 'cycle' or 'at'")
        needs = {
            "ignite": ("buildings",),
            "block": ("roads",),
            "aftershock": ("intensity",),
            "channel_down": ("channel",),
            "channel_up": ("channel",),
            "set": ("key", "value"),
        }[self.action]
        for key in needs:
            if getattr(self, key) in (None, []):
                raise ValueError(f"action {self.action!r} needs {key!r}")
        if self.action == "set" and self.key not in SETTABLE_KEYS:
            raise ValueError(f"'set' key {self.key!r} is not settable; expected one of {sorted(SETTABLE_KEYS)}")
        return self


SETTABLE_KEYS = {
    "police.clear_rate",
    "police.clear_distance",
    "police.epsilon",
    "disaster.random_ignition_rate",
    "disaster.passage_width",
    "comms.voice.dropout",
    "comms.radio.dropout",
    "comms.radio.failure",
    "comms.radio.budget_bytes",
}


#: keys added after content hashes were first written (resumed landscapes and chains compare
#: them): each is left out of the hash while at its default
KEYS_ADDED_SINCE_HASHES: dict[tuple[str, str], object] = {
    ("police", "knowledge"): "belief",
    ("map", "use_map_aftershocks"): True,
    ("disaster", "passage"): "width",
    ("movement", "agent_m_per_min"): 40.0,
    ("movement", "civilian_m_per_min"): 12.0,
}


class Scenario(_Section):
    # names recordings (recordings/NAME-SEED-POLICE.rrd): one file name, no folders
    name: Annotated[str, Field(min_length=1, max_length=200)] = Field(
        DEFAULT_NAME, description="Names the recordings: one file name, no folders (default: the file's name)."
    )
    description: str = Field("", description="Free text about the scenario.")
    map: MapSection = Field(MapSection(), description="The city the run takes place in.")
    population: PopulationSection = Field(PopulationSection(), description="Who starts where.")
    run: RunSection = Field(RunSection(), description="Seed and length of a run.")
    disaster: DisasterSection = Field(
        DisasterSection(), description="The earthquake, its debris, fires, and the score."
    )
    fire: FireSection = Field(FireSection(), description="The fire model.")
    fire_brigades: FireBrigadesSection = Field(FireBrigadesSection(), description="How fire brigades pick a fire.")
    perception: PerceptionSection = Field(PerceptionSection(), description="What an agent sees from where it stands.")
    movement: MovementSection = Field(MovementSection(), description="How fast people move along the roads.")
    comms: CommsSection = Field(CommsSection(), description="The two channels agents talk on.")
    police: PoliceSection = Field(PoliceSection(), description="How the police choose and clear paths.")
    recording: RecordingSection = Field(RecordingSection(), description="Which recordings a run writes, and where.")
    script: list[ScriptEntry] = Field(
        [], description="Timed actions: fires, aftershocks, blocked roads, channels down, changed settings."
    )
    # where the file was; map paths resolve against it (not part of the schema)
    base_dir: str = Field(default=".", exclude=True)
    # the file itself, so that errors about its map name it and the key (not part of the schema)
    source: str = Field(default="", exclude=True)

    @model_validator(mode="after")
    def _counts_for_generated_maps(self) -> Scenario:
        """Population counts place people on a generated city; a map from files brings its own,
        so a count set there would be silently ignored: an error instead."""
        if self.map.format == "generated":
            return self
        for key in ("civilians", "fire_brigades", "police_forces", "ambulance_teams", "refuges", "fire_points"):
            if getattr(self.population, key) != PopulationSection.model_fields[key].default:
                raise ValueError(
                    f"population.{key}: counts apply to generated maps; a {self.map.format} map brings its own "
                    f"population (keep fewer with population.keep.{key})"
                    if key != "refuges"
                    else f"population.refuges: counts apply to generated maps; a {self.map.format} map has its own refuges"
                )
        return self

    @model_validator(mode="after")
    def _lanes_need_a_legacy_map(self) -> Scenario:
        """Only a legacy ``road.bin`` records lanes; the lanes rule elsewhere would silently be the width rule."""
        if self.disaster.passage == "lanes" and self.map.format != "legacy":
            raise ValueError(
                f'disaster.passage: "lanes" needs the lane counts of a legacy map (road.bin); '
                f'a {self.map.format} map has none (use "width")'
            )
        return self

    @field_validator("name")
    @classmethod
    def _one_file_name(cls, name: str) -> str:
        if name in (".", "..") or any(c in name for c in "/\\") or any(ord(c) < 32 for c in name):
            raise ValueError("expected a file name (recordings are named by it): no folders, no control characters")
        return name

    @model_validator(mode="after")
    def _script_fits(self) -> Scenario:
        """Every script entry happens within the run, and a ``set`` value fits its key's range."""
        end = self.run.cycles * self.run.cycle_seconds
        for k, entry in enumerate(self.script):
            at = entry.at if entry.at is not None else entry.cycle * self.run.cycle_seconds
            if at > end:
                when = "at" if entry.at is not None else "cycle"
                raise ValueError(
                    f"script[{k}].{when}: happens at {at:g} s, after the run ends ({self.run.cycles} cycles, {end:g} s)"
                )
            if entry.action == "set":
                *sections, field = entry.key.split(".")
                node: BaseModel = self
                for part in sections:
                    node = getattr(node, part)
                try:
                    type(node).model_validate({**node.model_dump(), field: entry.value})
                except ValidationError as exc:
                    err = exc.errors()[0]
                    raise ValueError(f"script[{k}].value: {entry.value!r} for {entry.key}: {err['msg']}") from None
        return self

    def map_path(self) -> Path | None:
        if self.map.path is None:
            return None
        p = Path(self.map.path)
        return p if p.is_absolute() else Path(self.base_dir) / p

    def content_sha256(self) -> str:
        """The scenario's content, hashed: a resumed chain or landscape reuses a run only when
        this matches (a scenario file edited under the same name makes other runs)."""
        data = self.model_dump(mode="json")
        for (section, key), default in KEYS_ADDED_SINCE_HASHES.items():
            if data[section][key] == default:  # at its default, left out: older hashes stay valid
                del data[section][key]
                if not data[section]:  # a section added since, at its defaults
                    del data[section]
        content = json.dumps(data, sort_keys=True)
        return hashlib.sha256(content.encode()).hexdigest()

    def with_changes(self, **dotted: Any) -> Scenario:
        """A copy with dotted keys replaced (``police__clear_rate=5`` or {"police.clear_rate": 5})."""
        data = self.model_dump()
        for key, value in dotted.items():
            parts = key.replace("__", ".").split(".")
            node = data
            for part in parts[:-1]:
                node = node[part]
            node[parts[-1]] = value
        data["base_dir"] = self.base_dir
        data["source"] = self.source
        return Scenario.model_validate(data)


def default_scenario() -> Scenario:
    return Scenario()


def _format_location(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _one_line(exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = _format_location(tuple(p for p in err["loc"] if not str(p).startswith("function-after")))
    msg = err["msg"]
    # a check of the whole scenario (a model validator) names its own key: "script[0].cycle: ..."
    named = re.fullmatch(r"Value error, (\w+(?:\[\d+\])?(?:\.\w+)+): (.*)", msg, re.DOTALL)
    if loc == "(top level)" and named:
        return f"key {named.group(1)}: {named.group(2)}"
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif "input" in err and err["type"] != "missing" and not isinstance(err["input"], dict | list):
        msg = f"{msg} (got {err['input']!r})"
    more = f" (+{len(exc.errors()) - 1} more)" if len(exc.errors()) > 1 else ""
    return f"key {loc}: {msg}{more}"


def parse_scenario(data: dict[str, Any], *, source: str = "<scenario>", base_dir: str = ".") -> Scenario:
    if not isinstance(data, dict):
        raise TypeError(
            f"parse_scenario takes a dict of scenario keys (as a TOML file holds), not {type(data).__name__}"
        )
    for internal in ("base_dir", "source"):
        if internal in data:
            raise ScenarioError(f"key {internal}: unknown key", path=source)
    try:
        return Scenario.model_validate({**data, "base_dir": base_dir, "source": source})
    except ValidationError as exc:
        raise ScenarioError(_one_line(exc), path=source) from None


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read and validate a scenario file; ``None`` gives the embedded default."""
    if path is None:
        return default_scenario()
    path = Path(path)
    try:
        text = read_input(path, ScenarioError).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"byte offset {exc.start}: not UTF-8 text", path=path) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"malformed TOML: {exc}", path=path) from None
    if "name" not in data:
        data["name"] = path.stem
    scenario = parse_scenario(data, source=str(path), base_dir=str(path.parent))
    return with_resolved_map(scenario)


def with_resolved_map(scenario: Scenario) -> Scenario:
    """The scenario with its map folder made absolute when the search path finds it
    (``city.mapsearch``); unchanged otherwise: the map loader then names every place it looked."""
    if scenario.map.path is None:
        return scenario
    from rescue_des.city.mapsearch import find_map_folder

    found = find_map_folder(scenario.base_dir, scenario.map.path)
    if found is None:
        return scenario
    return scenario.model_copy(update={"map": scenario.map.model_copy(update={"path": str(found)})})


def json_schema() -> str:
    schema = Scenario.model_json_schema()
    schema["properties"].pop("base_dir", None)
    schema["properties"].pop("source", None)
    return json.dumps(schema, indent=2)
