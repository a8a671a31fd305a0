"""Contours drawn on a few frames (keyframes) and filled in across the frames between.

A structure's keyframes map a frame index to its polylines on that frame (pixel [col, row]
pairs, closed ones repeating their first point). A frame between two keyframes gets each
polyline blended linearly from the two (both resampled to the same number of points by arc
length, the second's start point turned to the one nearest the first's); frames outside the
keyframes' span get nothing, so a structure shows only where the author put it.
"""

from __future__ import annotations

import numpy as np

RESAMPLE_POINTS = 64


def _closed(line: np.ndarray) -> bool:
    return len(line) > 2 and np.allclose(line[0], line[-1])


def resample(line: np.ndarray, n: int = RESAMPLE_POINTS) -> np.ndarray:
    """`line` as n points evenly spaced along its length (a closed one stays closed)."""
    line = np.asarray(line, dtype=float)
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(line[:1], n, axis=0)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, line[:, 0]), np.interp(t, s, line[:, 1])], axis=1)


def _aligned(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b (closed, resampled like a) started at the point that best matches a's points, and
    run in a's direction."""
    ring = b[:-1]
    best, best_cost = b, np.inf
    for cand in (ring, ring[::-1]):
        for k in range(len(cand)):
            r = np.roll(cand, -k, axis=0)
            cost = float(np.sum((r - a[:-1]) ** 2))
            if cost < best_cost:
                best, best_cost = np.vstack([r, r[:1]]), cost
    return best


def blend(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    """The polyline u of the way from a to b (0 = a, 1 = b)."""
    closed = _closed(np.asarray(a)) and _closed(np.asarray(b))
    ra, rb = resample(a), resample(b)
    if closed:
        rb = _aligned(ra, rb)
    return (1.0 - u) * ra + u * rb


def contours_at(keys: dict[int, list], frame: int) -> list[np.ndarray]:
    """The polylines of one structure on `frame`: its keyframe's, or blended from the
    keyframes either side, or none outside their span."""
    if frame in keys:
        return [np.asarray(line, dtype=float) for line in keys[frame]]
    before = [k for k in keys if k < frame]
    after = [k for k in keys if k > frame]
    if not before or not after:
        return []
    k0, k1 = max(before), min(after)
    u = (frame - k0) / (k1 - k0)
    pairs = zip(keys[k0], keys[k1], strict=False)  # the polylines pair up by their order
    return [blend(np.asarray(a, float), np.asarray(b, float), u) for a, b in pairs]


def all_frames(keyframes: dict[str, dict[int, list]], count: int) -> dict[int, dict[str, list]]:
    """Every frame's polylines (case-format.md §6 layout: frame -> structure -> lines) for
    `count` frames, from each structure's keyframes."""
    out: dict[int, dict[str, list]] = {}
    for name, keys in keyframes.items():
        if not keys:
            continue
        for f in range(max(0, min(keys)), min(count - 1, max(keys)) + 1):
            lines = contours_at(keys, f)
            if lines:
                out.setdefault(f, {})[name] = [np.round(line, 2) for line in lines]
    return out
