"""The formed field kept between frames (docs/image-engine.md §2d "Cost"): the echo after
stages 1-3 (sampled, speckled and attenuated, through the PSF) depends on the plane, the
view, the tissue's sampling map and the beam, not on the gain, the TGC or the dynamic
range, which act after it (stage 4). A knob that only changes those, turned with the probe
held, re-uses the field and pays only for the frame's receiver noise and the compression.

The key is everything the field is made from, compared exactly (the arrays by content: a
pressed or beating tissue's map is made anew each frame, the same map gives the same
field): the plane, the view, the label image it was sampled with, the map's points on the
view and the map itself (the path above a zoomed view follows it), and the beam with its
compression-only settings taken out. Anything else changes the key and the field is formed
again: one field is kept, the last.
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np

#: the Beam's fields that act after the PSF (stage 4) or on the noise alone: not the field's
COMPRESSION_ONLY = {"gain_db": 0.0, "tgc_bands_db": (), "dynamic_range_db": 0.0, "noise": 0.0}


def field_beam(beam):
    """The beam with what does not change the formed field set to fixed values."""
    return dataclasses.replace(beam, **COMPRESSION_ONLY)


@dataclasses.dataclass(frozen=True)
class _Entry:
    key: tuple
    arrays: tuple  # copies of the array inputs (None where absent)
    field: np.ndarray  # the echo through the PSF (complex64), without the noise
    haze: np.ndarray | None  # stage 1's shadow haze (compress adds it)


class FieldCache:
    """The last formed field of one scanner, and how often a field was formed (`formed`)
    and re-used (`reused`)."""

    def __init__(self) -> None:
        self._entry: _Entry | None = None
        self._lock = threading.Lock()
        self.formed = 0
        self.reused = 0

    @staticmethod
    def key_of(plane, view, beam) -> tuple:
        return (np.asarray(plane, dtype=np.float64).tobytes(), view, field_beam(beam))

    @staticmethod
    def arrays_of(labels, at, sampling) -> tuple:
        a = (np.asarray(labels),)
        a += (None, None) if at is None else (np.asarray(at[0]), np.asarray(at[1]))
        a += (None, None) if sampling is None else (sampling.u, sampling.v)
        return a

    def get(self, key: tuple, arrays: tuple):
        """(field, haze) formed from these inputs, or None."""
        with self._lock:
            e = self._entry
        if (
            e is None
            or e.key != key
            or not all(_same(x, y) for x, y in zip(e.arrays, arrays, strict=True))
        ):
            return None
        self.reused += 1
        return e.field, e.haze

    def put(self, key: tuple, arrays: tuple, field: np.ndarray, haze) -> None:
        # one copy an array: the map's points on an unzoomed view are the map itself
        made: dict[int, np.ndarray] = {}
        for x in arrays:
            if x is not None and id(x) not in made:
                made[id(x)] = np.array(x, copy=True)
        copies = tuple(None if x is None else made[id(x)] for x in arrays)
        entry = _Entry(key, copies, field, haze)
        with self._lock:
            self._entry = entry
            self.formed += 1


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b)
