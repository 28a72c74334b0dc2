"""A JSON ``DecoderFactory`` for ``mcap.reader``, so that readers get dicts.

``make_reader(f, decoder_factories=[JsonDecoderFactory()]).iter_decoded_messages()`` yields
``(schema, channel, message, dict)`` for every message of a ``json`` channel.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from mcap.decoder import DecoderFactory
from mcap.records import Schema


class JsonDecoderFactory(DecoderFactory):
    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Callable[[bytes], Any] | None:
        return json.loads if message_encoding == "json" else None
