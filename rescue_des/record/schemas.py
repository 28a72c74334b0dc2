"""JSON Schema (draft 2020-12) of every MCAP channel: the message shapes the MCAP sink writes.

Each event channel's schema lists exactly the fields of ``Event.to_dict()`` (``kind`` plus the
dataclass fields) as required, with ``additionalProperties: false``, so a field added to an
event without its schema fails the tests. Floats that may be non-finite (values, features, α)
are written as ``null`` when NaN/±inf, since JSON has no such numbers.

``/events`` takes every other event kind: the schema checks the common part (``kind``, ``time``,
``cycle``) and, per known ``kind``, that kind's exact shape (``if``/``then``). ``CycleState`` is
recorded there as its summary, kind ``CycleSummary`` (see ``describe.cycle_summary``).
"""

from __future__ import annotations

import json

from rescue_des.police.features import FEATURE_NAMES
from rescue_des.record.describe import N_FIERYNESS
from rescue_des.world import KIND_NAMES

DRAFT = "https://json-schema.org/draft/2020-12/schema"
N_FEATURES = len(FEATURE_NAMES)

NUMBER = {"type": "number"}
NUMBER_OR_NULL = {"type": ["number", "null"]}
NONNEG = {"type": "number", "minimum": 0}
INT = {"type": "integer"}
COUNT = {"type": "integer", "minimum": 0}
STRING = {"type": "string"}
ALPHA = {"type": "array", "items": NUMBER_OR_NULL, "minItems": N_FEATURES, "maxItems": N_FEATURES}
INDICES = {"type": "array", "items": COUNT}


def _obj(title: str, kind: str | None, props: dict, description: str = "") -> dict:
    """An event-shaped object: kind, time, cycle and ``props``, all required, nothing else."""
    properties = {
        "kind": {"const": kind} if kind else STRING,
        "time": {**NONNEG, "description": "simulated seconds since the start"},
        "cycle": COUNT,
        **props,
    }
    out = {"title": title, "type": "object", "properties": properties}
    if description:
        out["description"] = description
    out["required"] = list(properties)
    out["additionalProperties"] = False
    return out


DECISION = _obj(
    "rescue_des.Decision",
    "Decision",
    {
        "agent": {**COUNT, "description": "human index of the police"},
        "police_index": COUNT,
        "chosen_path": {"type": "integer", "minimum": -1},
        "value": NUMBER_OR_NULL,
        "alpha": {**ALPHA, "description": "coefficients used, in order " + ", ".join(FEATURE_NAMES)},
        "candidates": {**INDICES, "description": "top candidate paths, best first"},
        "features": {"type": "array", "items": ALPHA, "description": "the eight c_i of each candidate"},
        "values": {"type": "array", "items": NUMBER_OR_NULL},
        "reason": STRING,
    },
    "A police's choice of path: V = Σ α c over the candidates.",
)

COEFFICIENTS = _obj(
    "rescue_des.CoefficientUpdate",
    "CoefficientUpdate",
    {
        "agent": COUNT,
        "police_index": COUNT,
        "method": STRING,
        "alpha_before": ALPHA,
        "alpha_after": ALPHA,
        "signals": {
            "type": "object",
            "additionalProperties": {"type": ["number", "string", "boolean", "null"]},
        },
    },
    "A learner's change of a police's coefficients.",
)

SCORE = _obj(
    "rescue_des.ScoreSample",
    "ScoreSample",
    {
        "score": NUMBER,
        "score_rsl21": NUMBER,
        "humans_alive": COUNT,
        "civilians_alive": COUNT,
        "hp_ratio": {"type": "number", "minimum": 0, "maximum": 1},
        "building_ratio": {"type": "number", "minimum": 0, "maximum": 1},
        "burning_buildings": COUNT,
        "burnt_buildings": COUNT,
        "blocked_roads": COUNT,
    },
)

MESSAGE = _obj(
    "rescue_des.Message",
    "Message",
    {
        "sender": COUNT,
        "receiver": {"type": "integer", "minimum": -1, "description": "-1: broadcast"},
        "channel": {"enum": ["radio", "voice"]},
        "topic": STRING,
        "size": COUNT,
        "sent": NONNEG,
        "status": {"enum": ["delivered", "failed", "over_budget", "channel_down", "no_receiver"]},
        "receivers": COUNT,
        "lost": COUNT,
    },
    "One message; `time` is when its fate was known, `sent` when it was sent.",
)

#: the exact shape of each kind on /events
EVENT_KINDS: dict[str, dict] = {
    "Earthquake": _obj(
        "Earthquake",
        "Earthquake",
        {
            "intensity": NONNEG,
            "damaged_buildings": COUNT,
            "blocked_roads": COUNT,
            "buried_humans": COUNT,
            "brokenness": {"type": "array", "items": NUMBER, "description": "(B,) per building"},
        },
    ),
    "Aftershock": _obj(
        "Aftershock", "Aftershock", {"intensity": NONNEG, "damaged_buildings": COUNT, "new_blocked_roads": COUNT}
    ),
    "Ignition": _obj("Ignition", "Ignition", {"buildings": INDICES, "cause": STRING}),
    "HumanDied": _obj(
        "HumanDied", "HumanDied", {"human": COUNT, "kind_of_human": {"enum": list(KIND_NAMES)}, "cause": STRING}
    ),
    "ScriptFired": _obj("ScriptFired", "ScriptFired", {"action": STRING, "detail": {"type": "object"}}),
    "RoadCleared": _obj(
        "RoadCleared", "RoadCleared", {"agent": COUNT, "road": COUNT, "cleared_m2": NONNEG, "remaining_m2": NONNEG}
    ),
    "AgentAction": _obj(
        "AgentAction", "AgentAction", {"agent": COUNT, "action": STRING, "target": INT, "detail": STRING}
    ),
    "CycleSummary": _obj(
        "CycleSummary",
        "CycleSummary",
        {
            "fieryness_counts": {
                "type": "array",
                "items": COUNT,
                "minItems": N_FIERYNESS,
                "maxItems": N_FIERYNESS,
                "description": "buildings per fieryness 0..8",
            },
            "burning": COUNT,
            "burnt": COUNT,
            "max_temperature": NUMBER,
            "mean_temperature": NUMBER,
            "roads_with_debris": COUNT,
            "impassable_roads": COUNT,
            "block_width_total": NONNEG,
            "humans_alive": COUNT,
            "humans_buried": COUNT,
        },
        "A CycleState digest; the arrays are in the Rerun recording.",
    ),
}

EVENTS = {
    "title": "rescue_des.Event",
    "description": "Every event kind without a channel of its own; `kind` says which.",
    "type": "object",
    "properties": {"kind": STRING, "time": NONNEG, "cycle": COUNT},
    "required": ["kind", "time", "cycle"],
    "allOf": [
        {"if": {"properties": {"kind": {"const": kind}}, "required": ["kind"]}, "then": schema}
        for kind, schema in EVENT_KINDS.items()
    ],
}

FOXGLOVE_LOG = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "title": "time",
            "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
            },
            "required": ["sec", "nsec"],
            "description": "Timestamp of log message",
        },
        "level": {
            "title": "foxglove.LogLevel",
            "description": "Log level",
            "oneOf": [
                {"title": name, "const": i}
                for i, name in enumerate(("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"))
            ],
        },
        "message": {"type": "string", "description": "Log message"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string", "description": "Filename"},
        "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"},
    },
    "required": ["timestamp", "level", "message", "name", "file", "line"],
}

#: topic -> schema; the schema's ``title`` is its MCAP schema name
CHANNELS: dict[str, dict] = {
    "/decision": DECISION,
    "/coefficients": COEFFICIENTS,
    "/score": SCORE,
    "/events": EVENTS,
    "/messages": MESSAGE,
    "/log": FOXGLOVE_LOG,
}

#: which channel an event kind goes to (everything else: /events)
TOPIC_OF_KIND = {
    "Decision": "/decision",
    "CoefficientUpdate": "/coefficients",
    "ScoreSample": "/score",
    "Message": "/messages",
}


def schema_name(topic: str) -> str:
    return CHANNELS[topic]["title"]


def schema_bytes(topic: str) -> bytes:
    """The schema as registered in the MCAP (with ``$schema``), canonical JSON."""
    return json.dumps({"$schema": DRAFT, **CHANNELS[topic]}, sort_keys=True, separators=(",", ":")).encode()
