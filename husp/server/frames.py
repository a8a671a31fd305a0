"""Binary image frames sent to the page over the WebSocket.

One WebSocket binary message per frame:

    offset 0   4 bytes  magic b"HUSF"
    offset 4   uint32   little-endian length J of the JSON metadata
    offset 8   J bytes  JSON (UTF-8): seq, t_src_ns, pose, width, height, encoding,
                        spacing_mm, depth_mm, contours, target ... (docs/architecture.md)
    then       padding to a multiple of 4 bytes
    then       the pixels: `raw` = width*height uint8 grey values, row-major, row 0 at the
               skin; `png` = a PNG file of the same image; `gpu` = none: the page draws
               the image itself from the JSON's `gpu` transforms (husp/server/volume.py)
    then       with contours (the JSON's `contours`, each {name, kind, colour, points: the
               number of points of each of its polylines}), all their points in that order,
               int32 little-endian (col, row) in tenths of a pixel: the outlines' 0.1 px as
               JSON numbers were, 9,436 points in 75 kB instead of 127 kB of JSON text the
               page had to parse (docs/app.md "Timing")
    then       with Doppler on (the JSON has `doppler`: mode, box_px [c0, r0, c1, r1],
               scale_cm_s, steer_deg), its map over the box, n = (c1-c0)*(r1-r0) pixels
               row-major: n int8 velocities (v / scale x 127, + towards the probe, 0 = no
               colour) then n uint8 powers -- the message's last 2n bytes

`raw` is the default: on loopback, sending 433 kB costs less than compressing it (see
`husp bench latency --encoding` and `husp bench socket_floor`, docs/app.md).

decode_frame (Python) and web/src/net/socket.ts decodeFrame (the page) give the contours
back as JSON had them: {name, kind, colour, polylines: [[[col, row], ...], ...]}.
"""

import io
import json
import struct

import numpy as np

from husp.server.jsonsafe import dumps_bytes

MAGIC = b"HUSF"


def encode_frame(meta: dict, image: np.ndarray, encoding: str = "raw", doppler=None) -> bytes:
    """`doppler`: the image's husp.scanner.doppler.DopplerMap (or None), sent after the
    pixels, its header in the JSON."""
    if np.ndim(image) != 2:
        raise ValueError(f"frame image must be 2-D grey, got shape {np.shape(image)}")
    h, w = np.shape(image)
    meta = dict(meta, width=int(w), height=int(h), encoding=encoding)
    outlines = b""
    if meta.get("contours"):
        meta["contours"], outlines = _contour_bytes(meta["contours"])
    if encoding == "gpu":  # the page draws it: the image's shape only, no pixels
        pixels = b""
    elif encoding == "raw":
        img = np.ascontiguousarray(image, dtype=np.uint8)
        pixels = img.tobytes()
    elif encoding == "png":
        pixels = encode_png(np.ascontiguousarray(image, dtype=np.uint8))
    else:
        raise ValueError(f"unknown frame encoding {encoding!r} (raw, png, gpu)")
    tail = b""
    if doppler is not None:
        meta["doppler"] = doppler.header()
        tail = _doppler_bytes(doppler)
    js = dumps_bytes(meta)  # no NaN/Infinity: the page could not parse them
    pad = (-(8 + len(js))) % 4
    return MAGIC + struct.pack("<I", len(js) + pad) + js + b" " * pad + pixels + outlines + tail


#: the outlines' points on the wire: int32 LE, tenths of a pixel
POINT_SCALE = 10.0


def _contour_bytes(contours: list[dict]) -> tuple[list[dict], bytes]:
    """Each contour's polylines out of the JSON (their lengths in `points`) and all their
    points as int32 (col, row) tenths of a pixel, in order (the 0.1 px the JSON's numbers
    were rounded to: shapes.contour). Polylines as arrays (shapes.contour_arrays) or lists."""
    heads, parts = [], []
    for c in contours:
        lines = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in c["polylines"]]
        heads.append({k: v for k, v in c.items() if k != "polylines"}
                     | {"points": [len(p) for p in lines]})  # fmt: skip
        parts.extend(lines)
    if not parts:
        return heads, b""
    pts = np.concatenate(parts) * POINT_SCALE
    if not np.all(np.isfinite(pts)) or np.abs(pts).max() >= 2**31:
        raise ValueError("a contour point is not finite or out of range")
    return heads, np.rint(pts).astype("<i4").tobytes()


def contour_size(meta: dict) -> int:
    """The bytes of the outlines' points after the pixels of a frame with this JSON."""
    return sum(8 * sum(c["points"]) for c in meta.get("contours") or ())


def _contours_from(meta: dict, data: bytes, start: int) -> list[dict]:
    """The JSON's contours with their polylines from the points at `start`."""
    out = []
    pts = np.frombuffer(data, dtype="<i4", count=contour_size(meta) // 4, offset=start)
    pts = (pts.reshape(-1, 2) / POINT_SCALE).tolist()
    k = 0
    for c in meta["contours"]:
        lines = []
        for n in c["points"]:
            lines.append(pts[k : k + n])
            k += n
        out.append({key: v for key, v in c.items() if key != "points"} | {"polylines": lines})
    return out


def _doppler_bytes(d) -> bytes:
    c0, r0, c1, r1 = d.box_px
    shape = (r1 - r0, c1 - c0)
    if d.velocity.shape != shape or d.power.shape != shape:
        raise ValueError(f"Doppler map must be {shape}, got {d.velocity.shape}")
    vel = np.ascontiguousarray(d.velocity, dtype=np.int8)
    return vel.tobytes() + np.ascontiguousarray(d.power, dtype=np.uint8).tobytes()


def doppler_size(meta: dict) -> int:
    """The bytes of the Doppler map at the end of a frame with this JSON (0: none)."""
    d = meta.get("doppler")
    if not d:
        return 0
    c0, r0, c1, r1 = d["box_px"]
    return 2 * (c1 - c0) * (r1 - r0)


def decode_frame(data: bytes) -> tuple[dict, np.ndarray]:
    """Inverse of encode_frame (used by tests and the benchmark)."""
    if data[:4] != MAGIC:
        raise ValueError("not a HUSP frame")
    (n,) = struct.unpack_from("<I", data, 4)
    meta = json.loads(data[8 : 8 + n])
    end = len(data) - doppler_size(meta) - contour_size(meta)
    if end < 8 + n:
        raise ValueError("a frame whose contours' points and Doppler map overrun it")
    body = data[8 + n : end]
    if meta.get("contours"):
        meta["contours"] = _contours_from(meta, data, end)
    if meta["encoding"] == "gpu":
        img = np.zeros((0, 0), np.uint8)  # drawn by the page
    elif meta["encoding"] == "raw":
        img = np.frombuffer(body, dtype=np.uint8).reshape(meta["height"], meta["width"])
    else:
        from PIL import Image

        img = np.asarray(Image.open(io.BytesIO(body)))
    return meta, img


def decode_doppler(data: bytes) -> tuple[dict, np.ndarray, np.ndarray] | None:
    """The `doppler` header and its (velocity int8, power uint8) maps of an encoded frame,
    or None for a frame without Doppler (tests and the benchmark)."""
    (n,) = struct.unpack_from("<I", data, 4)
    meta = json.loads(data[8 : 8 + n])
    size = doppler_size(meta)
    if not size:
        return None
    c0, r0, c1, r1 = meta["doppler"]["box_px"]
    shape = (r1 - r0, c1 - c0)
    tail = data[len(data) - size :]
    vel = np.frombuffer(tail[: size // 2], dtype=np.int8).reshape(shape)
    return meta["doppler"], vel, np.frombuffer(tail[size // 2 :], dtype=np.uint8).reshape(shape)


def encode_png(img: np.ndarray) -> bytes:
    # Pillow is a dependency of matplotlib, so it is present wherever husp is installed.
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(img, mode="L").save(buf, format="PNG", compress_level=1)
    return buf.getvalue()
