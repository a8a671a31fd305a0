"""Tissue textures for the B-mode synthesiser: where, inside a structure, the scatterers
are stronger or weaker than the tissue's mean, and which echoes are coherent along the
fibres (tendon fibrils, muscle septa, epineurium) so a long-axis cut shows lines.

Every function works on one structure's bounding box and returns arrays over it. The 2-D
patterns are "extruded" along the limb axis (y, or the tube's own centreline): a pattern
P(u, w) sampled at the voxel's cross-section coordinates, so a short-axis cut shows the
pattern itself (dots, a honeycomb, a polygon network) and a long-axis cut shows lines.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def random_phase_field(rng: np.random.Generator, shape) -> np.ndarray:
    """Unit complex phasors exp(i*phi), phi uniform: a coherent texture's phase per (u, w)."""
    return np.exp(1j * rng.uniform(0, 2 * np.pi, shape)).astype(np.complex64)


def voronoi_boundaries(rng: np.random.Generator, shape, cell_px: float, keep: float) -> np.ndarray:
    """Boolean 2-D map of the boundaries of a random Voronoi tessellation with cells of about
    `cell_px` pixels; a random `keep` share of the boundary survives, broken into segments
    (perimysial septa are seen as dots and short lines, "starry sky", not a closed mesh)."""
    n = max(int(shape[0] * shape[1] / cell_px**2), 4)
    seeds = np.zeros(shape, dtype=np.int32)
    seeds[rng.integers(0, shape[0], n), rng.integers(0, shape[1], n)] = np.arange(1, n + 1)
    _, idx = ndimage.distance_transform_edt(seeds == 0, return_indices=True)
    cells = seeds[idx[0], idx[1]]
    edge = np.zeros(shape, dtype=bool)
    edge[1:, :] |= cells[1:, :] != cells[:-1, :]
    edge[:, 1:] |= cells[:, 1:] != cells[:, :-1]
    breaks = ndimage.gaussian_filter(rng.standard_normal(shape), cell_px / 6.0)
    return edge & (breaks > np.quantile(breaks, 1.0 - keep))


def fibril_pattern(rng: np.random.Generator, shape, dot_px: float, share: float) -> np.ndarray:
    """Dense small bright dots (tendon fibre bundles in short axis): a smoothed random field
    thresholded at its top `share`."""
    f = ndimage.gaussian_filter(rng.standard_normal(shape), dot_px / 2.0)
    return f > np.quantile(f, 1.0 - share)


def sample_bilinear(pattern: np.ndarray, fu: np.ndarray, fw: np.ndarray) -> np.ndarray:
    """pattern at fractional indices (fu, fw), bilinear, wrapped: an extruded texture that
    follows a drifting centreline shifts smoothly instead of in one-voxel steps."""
    u0, w0 = np.floor(fu).astype(np.int64), np.floor(fw).astype(np.int64)
    a, b = (fu - u0).astype(np.float32), (fw - w0).astype(np.float32)
    n0, n1 = pattern.shape
    u0, w0 = np.mod(u0, n0), np.mod(w0, n1)
    u1, w1 = np.mod(u0 + 1, n0), np.mod(w0 + 1, n1)
    return (
        pattern[u0, w0] * ((1 - a) * (1 - b))
        + pattern[u1, w0] * (a * (1 - b))
        + pattern[u0, w1] * ((1 - a) * b)
        + pattern[u1, w1] * (a * b)
    )


def fascicle_layout(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Fascicle centres in the unit disc (kept 0.12 apart and inside 0.8) and their radii as
    fractions of the nerve's minor semi-axis: a nerve's fascicles fill it like a honeycomb."""
    centres: list[np.ndarray] = []
    tries = 0
    while len(centres) < n and tries < 20000:
        tries += 1
        p = rng.uniform(-0.8, 0.8, 2)
        if p @ p > 0.8**2:
            continue
        if all(np.hypot(*(p - q)) > 0.33 for q in centres):
            centres.append(p)
    c = np.array(centres) if centres else np.zeros((0, 2))
    r = rng.uniform(0.26, 0.4, len(c))
    return c, r
