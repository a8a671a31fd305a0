"""The one JSON encoder for everything the server sends to a page (WebSocket messages,
HTTP answers, the JSON header of image frames).

Python's json writes NaN and Infinity as bare `NaN`/`Infinity`, which are not JSON: the
browser's JSON.parse throws on the whole message, so one non-finite number from a probe, a
recording or a case would blank the page's status or image. Every message is therefore
written with allow_nan=False; one that holds a non-finite number is written again with
those numbers as null (and the server logs it, at most once a minute).
"""

import json
import logging
import math
import time

import orjson

log = logging.getLogger("husp.server")

_SEPARATORS = (",", ":")
_LOG_EVERY_S = 60.0
_last_log = -math.inf


def finite(obj):
    """obj with every non-finite float replaced by None (dicts, lists and tuples walked)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    return obj


def dumps(obj) -> str:
    """JSON text a browser can parse: no NaN, no Infinity."""
    global _last_log
    try:
        return json.dumps(obj, separators=_SEPARATORS, allow_nan=False)
    except ValueError:  # a non-finite number somewhere: the rare path walks the message
        now = time.monotonic()
        if now - _last_log > _LOG_EVERY_S:
            _last_log = now
            kind = obj.get("type", "?") if isinstance(obj, dict) else type(obj).__name__
            log.warning("non-finite number in a %r message sent as null", kind)
        return json.dumps(finite(obj), separators=_SEPARATORS, allow_nan=False)


def dumps_bytes(obj) -> bytes:
    """dumps(obj) as UTF-8 bytes, written by orjson: the same JSON, about 30 times faster on
    an image frame's header, whose contours hold thousands of coordinates (json.dumps took
    3-15 ms a frame there, orjson 0.1-0.5 ms). orjson writes a non-finite number as null by
    itself, without the log line; anything it cannot write goes through dumps()."""
    try:
        return orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY)
    except TypeError:  # orjson.JSONEncodeError: e.g. an int beyond 64 bits
        return dumps(obj).encode()
