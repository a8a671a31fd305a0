"""Binary image frames sent to the page over the WebSocket.

One WebSocket binary message per frame:

    offset 0   4 bytes  magic b"HUSF"
    offset 4   uint32   little-endian length J of the JSON metadata
    offset 8   J bytes  JSON (UTF-8): seq, t_src_ns, pose, width, height, encoding,
                        spacing_mm, depth_mm, contours, target ... (docs/architecture.md)
    then       padding to a multiple of 4 bytes
    then       the pixels: `raw` = width*height uint8 grey values, row-major, row 0 at the
               skin; `png` = a PNG file of the same image

`raw` is the default: on loopback, sending 256 kB costs less than compressing it (see
`husp bench latency --encoding`, docs/app.md).
"""

import io
import json
import struct

import numpy as np

from husp.server.jsonsafe import dumps_bytes

MAGIC = b"HUSF"


def encode_frame(meta: dict, image: np.ndarray, encoding: str = "raw") -> bytes:
    img = np.ascontiguousarray(image, dtype=np.uint8)
    if img.ndim != 2:
        raise ValueError(f"frame image must be 2-D grey, got shape {img.shape}")
    meta = dict(meta, width=int(img.shape[1]), height=int(img.shape[0]), encoding=encoding)
    if encoding == "raw":
        pixels = img.tobytes()
    elif encoding == "png":
        pixels = encode_png(img)
    else:
        raise ValueError(f"unknown frame encoding {encoding!r} (raw, png)")
    js = dumps_bytes(meta)  # no NaN/Infinity: the page could not parse them
    pad = (-(8 + len(js))) % 4
    return MAGIC + struct.pack("<I", len(js) + pad) + js + b" " * pad + pixels


def decode_frame(data: bytes) -> tuple[dict, np.ndarray]:
    """Inverse of encode_frame (used by tests and the benchmark)."""
    if data[:4] != MAGIC:
        raise ValueError("not a HUSP frame")
    (n,) = struct.unpack_from("<I", data, 4)
    meta = json.loads(data[8 : 8 + n])
    body = data[8 + n :]
    if meta["encoding"] == "raw":
        img = np.frombuffer(body, dtype=np.uint8).reshape(meta["height"], meta["width"])
    else:
        from PIL import Image

        img = np.asarray(Image.open(io.BytesIO(body)))
    return meta, img


def encode_png(img: np.ndarray) -> bytes:
    # Pillow is a dependency of matplotlib, so it is present wherever husp is installed.
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(img, mode="L").save(buf, format="PNG", compress_level=1)
    return buf.getvalue()
