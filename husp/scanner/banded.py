"""The formed image's per-pixel numpy steps in bands of rows over both cores
(husp.cases.bands; docs/image-engine.md §2d "Cost"): the look-ups of stage 1 (the echo codes'
amplitudes, the labels' attenuation and tissue) and the frame's receiver noise added to the
kept field. numpy releases the GIL in `take` and in its ufunc loops, so the bands run in
parallel; every value is the one the same call on the whole image gives (each pixel's is
its own).
"""

from __future__ import annotations

import numpy as np

from husp.cases import bands


def take(pairs: list[tuple[np.ndarray, np.ndarray]]) -> list[np.ndarray]:
    """[np.take(table, index) for table, index in pairs]: the indices (H, W) each, of one
    shape, every one within its table (a code of a 256-entry table, a label clipped to the
    table's last): out of range is a ValueError, as np.take's."""
    if not pairs:
        return []
    shape = np.shape(pairs[0][1])
    bounds: dict[int, tuple[int, int]] = {}  # each index image's range, once (one pass each)
    for table, index in pairs:
        if np.shape(index) != shape:
            raise ValueError(f"banded take: index images of {shape} and {np.shape(index)}")
        if np.asarray(index).dtype == np.uint8 and len(table) >= 256:
            continue  # a code: every value is in the table
        if not index.size:
            continue
        if id(index) not in bounds:
            bounds[id(index)] = (int(index.min()), int(index.max()))
        lo, hi = bounds[id(index)]
        if lo < 0 or hi >= len(table):
            raise ValueError(f"banded take: an index outside a table of {len(table)}")
    outs = [np.empty(shape, np.asarray(t).dtype) for t, _ in pairs]
    if len(shape) != 2:
        for (t, i), o in zip(pairs, outs, strict=True):
            np.take(t, i, out=o, mode="clip")
        return outs
    h, w = shape

    def band(r0: int, r1: int) -> None:
        # mode "clip": np.take's unbuffered path (the indices are checked above)
        for (t, i), o in zip(pairs, outs, strict=True):
            np.take(t, i[r0:r1], out=o[r0:r1], mode="clip")

    bands.run(band, h, h * w * len(pairs))
    return outs


def add_rolled(field: np.ndarray, period: np.ndarray, dy: int, dx: int, amplitude) -> np.ndarray:
    """field + amplitude x np.roll(period, (-dy, -dx), (0, 1)) (complex64, (H, W) each), a new
    image: receiver_noise's frame added to the kept field (which stays as it was), without
    the frame's own image."""
    h, w = field.shape
    if period.shape != (h, w):
        raise ValueError(f"noise period {period.shape} for a field of {(h, w)}")
    out = np.empty((h, w), np.complex64)
    a = np.float32(amplitude)
    w1 = w - dx

    def band(r0: int, r1: int) -> None:
        # output row r shows period row (r + dy) mod h: the band in at most two runs
        r = r0
        while r < r1:
            src = (r + dy) % h
            n = min(r1 - r, h - src)
            o = out[r : r + n]
            np.multiply(period[src : src + n, dx:], a, out=o[:, :w1])
            np.multiply(period[src : src + n, :dx], a, out=o[:, w1:])
            o += field[r : r + n]
            r += n

    bands.run(band, h, h * w)
    return out


def scale_rows(field: np.ndarray, amplitude: np.ndarray, row_norm: np.ndarray) -> np.ndarray:
    """field *= amplitude x row_norm (complex64 (H, W), float32 (H, W) and (H, 1)), in place:
    the scatterers times the diffuse echo and the rows' PSF normalisation (the same values
    as `field * (amplitude * row_norm)`). Returns `field`."""
    h, w = field.shape
    if amplitude.shape != (h, w) or np.shape(row_norm) != (h, 1):
        raise ValueError(f"scale rows: {amplitude.shape} and {np.shape(row_norm)} for {(h, w)}")

    def band(r0: int, r1: int) -> None:
        field[r0:r1] *= amplitude[r0:r1] * row_norm[r0:r1]

    bands.run(band, h, h * w)
    return field


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * b ((H, W) each; numpy's result type), a new image."""
    if a.shape != b.shape or a.ndim != 2:
        raise ValueError(f"banded multiply: images of {a.shape} and {b.shape}")
    h, w = a.shape
    out = np.empty((h, w), np.result_type(a, b))

    def band(r0: int, r1: int) -> None:
        np.multiply(a[r0:r1], b[r0:r1], out=out[r0:r1])

    bands.run(band, h, h * w)
    return out


def rows_holding(values: np.ndarray) -> dict[float, tuple[int, int]]:
    """{v: (first row, last row) holding v} for each positive value v of an (H, W) image, in
    increasing v: np.unique(values[values > 0]) and each one's rows (np.nonzero((values ==
    v).any(axis=1))), each band's own and then merged."""
    if values.ndim != 2:
        raise ValueError(f"rows holding: an image, not {values.shape}")
    h, w = values.shape

    def band(r0: int, r1: int) -> dict:
        part = values[r0:r1]
        found = {}
        for v in np.unique(part[part > 0]):
            held = np.nonzero((part == v).any(axis=1))[0]
            found[v.item()] = (r0 + int(held[0]), r0 + int(held[-1]))
        return found

    merged: dict[float, tuple[int, int]] = {}
    for found in bands.run(band, h, h * w):
        for v, (a, b) in found.items():
            lo, hi = merged.get(v, (a, b))
            merged[v] = (min(lo, a), max(hi, b))
    return dict(sorted(merged.items()))
