"""Read a rescue_des MCAP back into dicts, also when the run was killed and the file is cut short.

``read_mcap`` streams the records from the start (it needs no summary section), keeps every
message of every whole chunk, and stops at the first damaged or missing record.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path

import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader


@dataclass
class McapContent:
    messages: dict[str, list[dict]]  # topic -> payloads, in file order
    partial: bool  # True when the file ends before its footer (or is damaged)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    schemas: dict[str, dict] = field(default_factory=dict)  # topic -> JSON Schema
    schema_names: dict[str, str] = field(default_factory=dict)  # topic -> schema name
    log_times: dict[str, list[int]] = field(default_factory=dict)
    error: str = ""


class _Clamped:
    """A file whose reads never ask for more than is left: a damaged record length (say 2^60)
    then reads short and ends the stream, instead of allocating that much memory."""

    def __init__(self, f, size: int) -> None:
        self.f, self.size = f, size

    def read(self, n: int = -1) -> bytes:
        left = max(self.size - self.f.tell(), 0)
        return self.f.read(left if n is None or n < 0 else min(n, left))


def read_mcap_content(path: str | Path) -> McapContent:
    out = McapContent(messages={}, partial=True)
    schema_by_id: dict[int, Schema] = {}
    topic_by_channel: dict[int, str] = {}
    with open(path, "rb") as f:
        stream = _Clamped(f, Path(path).stat().st_size)
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schema_by_id[record.id] = record
                elif isinstance(record, Channel):
                    topic_by_channel[record.id] = record.topic
                    out.messages.setdefault(record.topic, [])
                    out.log_times.setdefault(record.topic, [])
                    schema = schema_by_id.get(record.schema_id)
                    if schema is not None:
                        out.schema_names[record.topic] = schema.name
                        if schema.encoding == "jsonschema":
                            out.schemas[record.topic] = json.loads(schema.data)
                elif isinstance(record, Message):
                    topic = topic_by_channel[record.channel_id]
                    out.messages[topic].append(json.loads(record.data))
                    out.log_times[topic].append(record.log_time)
                elif isinstance(record, Metadata):
                    out.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, DataEnd | Footer):
                    out.partial = False
        except (EOFError, EndOfFile, struct.error):  # the file ends inside a record: cut off (a killed run)
            out.partial = True
        except (McapError, zstandard.ZstdError, ValueError, OverflowError, KeyError) as exc:
            # a damaged record (a flipped length, an unknown channel id) ends what can be read
            out.partial = True
            out.error = f"{type(exc).__name__}: {exc}"
    return out


def read_mcap(path: str | Path) -> tuple[dict[str, list[dict]], bool]:
    """``(topic -> list of message dicts, partial)``; a truncated file gives a prefix and True."""
    content = read_mcap_content(path)
    return content.messages, content.partial
