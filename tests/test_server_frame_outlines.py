"""A frame's outlines ride after its pixels as int32 tenths of a pixel (husp/server/frames.py),
not as JSON text the page must parse: decoded, they are exactly what the JSON carried (the
0.1 px the server rounds them to), the JSON is a fraction of its old size, and a point that
is not finite, or a message shorter than its JSON says, is refused with a clear error."""

import json
import struct

import numpy as np
import pytest

from husp.server import shapes
from husp.server.frames import decode_frame, encode_frame
from husp.server.library import CaseLibrary
from husp.server.pose import Pose


def _frame(tiny_library):
    live = CaseLibrary(tiny_library).get("tiny")
    pose = Pose(x_mm=-1.5, y_mm=0.0)  # over the tiny case's nerve
    image, header = live.frame(pose, contours=True)
    return image, header, shapes.frame(header, live.id, pose, 0)


def test_outlines_come_back_exactly_as_the_json_had_them(tiny_library):
    image, header, meta = _frame(tiny_library)
    assert header["contours"] and any(c["polylines"] for c in header["contours"])
    data = encode_frame(meta, image, "raw")
    (n,) = struct.unpack_from("<I", data, 4)
    wire = json.loads(data[8 : 8 + n])
    assert all("polylines" not in c for c in wire["contours"])
    got, pixels = decode_frame(data)
    # every point to the last bit, as the JSON had them (shapes.contour: 0.1 px)
    as_json = [dict(c, polylines=[np.asarray(p).round(1).tolist() for p in c["polylines"]])
               for c in header["contours"]]  # fmt: skip
    assert got["contours"] == as_json
    assert np.array_equal(pixels, image)  # and the image untouched
    # the points as 8 bytes each after the pixels, nothing else
    points = sum(len(p) for c in header["contours"] for p in c["polylines"])
    assert len(data) == 8 + n + image.size + 8 * points


def test_a_point_not_finite_is_refused(tiny_library):
    image, header, meta = _frame(tiny_library)
    bad = dict(meta, contours=[dict(meta["contours"][0], polylines=[[[1.0, float("nan")]]])])
    with pytest.raises(ValueError, match="not finite"):
        encode_frame(bad, image, "raw")


def test_a_message_shorter_than_its_json_says_is_refused(tiny_library):
    image, header, meta = _frame(tiny_library)
    data = encode_frame(meta, image, "raw")
    (n,) = struct.unpack_from("<I", data, 4)
    with pytest.raises(ValueError, match="overrun"):  # cut inside the JSON's promise
        decode_frame(data[: 8 + n + 4])


def test_outlines_between_png_pixels_and_a_doppler_map(tiny_library):
    """The order on the wire: pixels (here a PNG), the outlines' points, the Doppler map
    last; each decoder finds each part from the JSON."""
    from husp.scanner.doppler import DopplerMap
    from husp.server.frames import decode_doppler

    image, header, meta = _frame(tiny_library)
    rng = np.random.default_rng(0)
    vel = rng.integers(-127, 128, (3, 5), dtype=np.int8)
    power = rng.integers(0, 256, (3, 5), dtype=np.uint8)
    dmap = DopplerMap("colour", (2, 1, 7, 4), (0.0, 0.0, 1.0, 1.0), vel, power, 30.0, 0.0)
    data = encode_frame(meta, image, "png", dmap)
    got, pixels = decode_frame(data)
    assert np.array_equal(pixels, image)
    assert [len(p) for c in got["contours"] for p in c["polylines"]] == [
        len(p) for c in header["contours"] for p in c["polylines"]
    ]
    head, v, pw = decode_doppler(data)
    assert np.array_equal(v, vel) and np.array_equal(pw, power)
