"""Scenario files: defaults, the shipped files, and one clear error per kind of bad input."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from pydantic import ValidationError

from rescue_des.errors import ScenarioError
from rescue_des.scenario import Scenario, default_scenario, json_schema, load_scenario

REPO = Path(__file__).resolve().parents[1]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_minimal_scenario_gets_defaults(tmp_path):
    s = load_scenario(write(tmp_path, '[map]\nformat = "legacy"\npath = "maps/vc"\n'))
    assert s.run.cycles == 300 and s.police.free_police == 2 and s.name == "s"
    assert s.map_path() == tmp_path / "maps" / "vc"


def test_shipped_default_equals_embedded_default():
    shipped = load_scenario(REPO / "scenarios" / "virtual_city.toml")
    assert shipped.model_dump() == default_scenario().model_dump()


def test_every_shipped_scenario_validates():
    files = sorted((REPO / "scenarios").glob("*.toml"))
    assert files
    for f in files:
        load_scenario(f)


def test_schema_is_json_and_lists_sections():
    schema = json.loads(json_schema())
    assert {"map", "population", "run", "disaster", "comms", "police", "recording", "script"} <= set(
        schema["properties"]
    )


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('[map]\nformat = "legacy"\npaht = "x"\n', "key map.paht: unknown key"),
        ('[run]\ncycles = "many"\n', "key run.cycles"),
        ("[population]\ncivilians = -1\n", "key population.civilians"),
        ("[comms.voice]\ndropout = 1.5\n", "key comms.voice.dropout"),
        ('[map]\nformat = "gml"\n', "map.path is required"),
        ('[map]\nformat = "shapefile"\n', "key map.format"),
        ('[[script]]\naction = "ignite"\ncycle = 3\n', "needs 'buildings'"),
        ('[[script]]\naction = "set"\ncycle = 3\nkey = "run.seed"\nvalue = 3\n', "not settable"),
        ('[fire_brigades]\ntarget = "closest"\n', "key fire_brigades.target"),
        ("[fire_brigades]\nleast_fiery_stage_m = -1\n", "key fire_brigades.least_fiery_stage_m"),
        ('[disaster]\ndebris = "sometimes"\n', "key disaster.debris"),
        ('[police]\nknowledge = "everything"\n', "key police.knowledge"),
        ("[movement]\nagent_m_per_min = 0\n", "key movement.agent_m_per_min"),
        ('[movement]\ncivilian_m_per_min = "slow"\n', "key movement.civilian_m_per_min"),
        ("[map\n", "malformed TOML"),
        ('base_dir = "/"\n', "unknown key"),
    ],
)
def test_bad_scenarios(tmp_path, text, expected):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert expected in msg and str(path) in msg and "\n" not in msg


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "nope.toml")


def test_with_changes_revalidates():
    s = default_scenario().with_changes(**{"police.clear_rate": 5.0})
    assert s.police.clear_rate == 5.0
    with pytest.raises(ValidationError):
        default_scenario().with_changes(**{"police.clear_rate": -1.0})


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[police]\nclear_rate = 0\n", "key police.clear_rate"),
        ('[[script]]\naction = "set"\ncycle = 3\nkey = "police.clear_rate"\nvalue = "fast"\n', "police.clear_rate"),
        ('[[script]]\naction = "set"\ncycle = 3\nkey = "police.clear_rate"\nvalue = -50.0\n', "greater than 0"),
        ('[[script]]\naction = "set"\ncycle = 3\nkey = "comms.radio.dropout"\nvalue = 7\n', "less than or equal to 1"),
        ('[run]\ncycles = 20\n[[script]]\naction = "ignite"\ncycle = 50\nbuildings = [1]\n', "after the run ends"),
    ],
)
def test_script_values_and_times_are_checked(tmp_path, text, expected):
    with pytest.raises(ScenarioError, match=expected):
        load_scenario(write(tmp_path, text))


def test_clairvoyant_police_are_another_content_and_the_default_keeps_its_hash():
    """``[police] knowledge`` left at "belief", ``[map] use_map_aftershocks`` at true and
    ``[disaster] passage`` at "width" and ``[movement]`` at its speeds are left out of the content hash (resumed chains and
    landscapes from before the keys still match); "truth", false and "lanes" are other content."""
    scen = Scenario()
    assert scen.with_changes(**{"police.knowledge": "belief"}).content_sha256() == scen.content_sha256()
    assert scen.with_changes(**{"police.knowledge": "truth"}).content_sha256() != scen.content_sha256()
    assert scen.with_changes(**{"map.use_map_aftershocks": True}).content_sha256() == scen.content_sha256()
    assert scen.with_changes(**{"map.use_map_aftershocks": False}).content_sha256() != scen.content_sha256()
    legacy = scen.with_changes(**{"map.format": "legacy", "map.path": "somewhere"})
    assert legacy.with_changes(**{"disaster.passage": "width"}).content_sha256() == legacy.content_sha256()
    assert legacy.with_changes(**{"disaster.passage": "lanes"}).content_sha256() != legacy.content_sha256()
    for key, other in (("movement.agent_m_per_min", 333.0), ("movement.civilian_m_per_min", 50.0)):
        assert scen.with_changes(**{key: other}).content_sha256() != scen.content_sha256()
    data = scen.model_dump(mode="json")
    del data["police"]["knowledge"]
    del data["map"]["use_map_aftershocks"]
    del data["disaster"]["passage"]
    del data["movement"]  # a section added since: at its defaults, as if it were not there
    assert scen.content_sha256() == hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()
