"""Bands of image rows over a small thread pool, one band a core: how the per-frame work
of a large image (reslice, anisotropy) uses both cores of the machines this runs on. The
kernels that run in a band release the GIL (scipy.ndimage; ctypes calls into
firmware/render/), so the bands run in parallel."""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

WORKERS = max(1, min(4, os.cpu_count() or 1))
POOL = ThreadPoolExecutor(WORKERS, thread_name_prefix="bands") if WORKERS > 1 else None
MIN_BAND_PIXELS = 32768  # below this a thread hand-off costs more than it saves


def edges(rows: int, pixels: int) -> list[tuple[int, int]]:
    """[start, stop) of each band of an image of `rows` rows and `pixels` pixels."""
    n = min(WORKERS, max(1, pixels // MIN_BAND_PIXELS)) if POOL is not None else 1
    # in integers: the cuts np.linspace(0, rows, n + 1).astype(int) made (for n <= 4 its
    # i * rows / n never lands just below a whole number), without its ~10 us a banded call
    cuts = [i * rows // n for i in range(n + 1)]
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]


def run(band: Callable[[int, int], object], rows: int, pixels: int) -> list:
    """band(start, stop) for each band (in the calling thread when there is one band), in
    order of the bands: their results."""
    return run_parts(band, edges(rows, pixels))


def run_parts(band: Callable[[int, int], object], parts: list[tuple[int, int]]) -> list:
    """band(start, stop) for each of `parts` (bands the caller cut, e.g. by their work), one
    a core: their results in order."""
    if len(parts) < 2 or POOL is None:
        return [band(a, b) for a, b in parts] if parts else []
    # the first band in the calling thread, which would only wait: one hand-off fewer a
    # call (on a loaded machine a woken thread can wait milliseconds for a core)
    futures = [POOL.submit(band, a, b) for a, b in parts[1:]]
    try:
        first = band(*parts[0])
    except BaseException:
        for f in futures:  # the other bands end before the error leaves (their outputs)
            f.exception()
        raise
    return [first] + [f.result() for f in futures]
