"""What an image shows where it reaches past the case's data: the deepest tissue goes on.

A case's volume ends a little below its image's depth, but a scanner shows tissue all the
way down, fading into the receiver's noise. Two ways reach past the data: a console depth
deeper than the case's, and a pressed column, which brings up into the image tissue from
below the volume (husp.tissue.compression: the rows a shortened column shows come from
deeper). Both get the same rule, in the two ways an image is made (docs/image-engine.md
§2d, docs/tissue.md §2):

- the image formed at render time (husp.scanner.synthesis) repeats, down each column, the
  labels and diffuse echo of its last row inside the data (`extend_below`); the speckle
  there comes from the tissue's lattice like anywhere else and the attenuation goes on, so
  the deep tissue fades into the noise;
- the built grey image (a finished image: its speckle cannot be re-formed) is sampled
  mirrored back into the data about the volume's last point down each column
  (`fold_into_data`): the deepest tissue's texture goes on, continuous at the seam, where
  the plain sampling would read the volume's black outside.
"""

from __future__ import annotations

import numpy as np

from husp.cases import kernel
from husp.cases.reslice import plane_to_index
from husp.cases.volume import Volume

#: a folded point stays this far (plane pixels) inside the last sample the trilinear
#: reslice takes as inside (index n - 1)
FOLD_MARGIN_PX = 1e-3


def inside_data(volume: Volume, plane: np.ndarray, u, v, margin: float = 0.0) -> np.ndarray:
    """Whether plane point (u, v) (pixels, arrays that broadcast) lies inside the volume's
    grid, within `margin` voxels of its outer samples (0: where the trilinear reslice
    still reads the data; the nearest one reads half a voxel further)."""
    a = plane_to_index(volume, plane)
    inside = np.ones(np.broadcast(u, v).shape, dtype=bool)
    for i, n in enumerate(volume.shape):
        x = a[i, 0] * u + a[i, 1] * v + a[i, 3]
        inside &= (x >= -margin) & (x <= n - 1 + margin)
    return inside


def extend_below(inside: np.ndarray, *images: np.ndarray) -> None:
    """Below the last row inside the data of each column, repeat that row (in place): the
    deepest tissue goes on beyond the case's volume."""
    h = inside.shape[0]
    any_in = inside.any(axis=0)
    last = np.where(any_in, h - 1 - np.argmax(inside[::-1], axis=0), -1)
    rows = np.arange(h)[:, None]
    below = (rows > last[None, :]) & any_in[None, :]
    if not below.any():
        return
    src, cols = np.maximum(last, 0), np.arange(inside.shape[1])
    for img in images:
        # each column's last row inside, written where the column is below it: one pass
        # (the boolean gather and scatter it replaces took 2 ms a zoomed femoral frame)
        np.copyto(img, np.broadcast_to(img[src, cols][None, :], img.shape), where=below)


def fold_into_data(
    volume: Volume,
    plane: np.ndarray,
    map_u: np.ndarray,
    map_v: np.ndarray,
    engine: str | None = "reference",
) -> np.ndarray:
    """The map's rows (`map_v`, (H, W)) with every point below the volume's last sample
    along its column (v past it, the column's u inside the grid) mirrored back above it:
    v' = 2 v_last - v, kept inside the data. Points beside the volume (no v of their
    column is inside) are left as they are. Returns the new map_v (float32). engine
    'fast': the point-by-point part in C (firmware/render/husp_fold.c, the same rows);
    'reference': numpy; None: the default engine (husp.cases.kernel)."""
    a = plane_to_index(volume, plane)
    # most frames (a beating artery, light pressure) stay inside the data: a look down each
    # plain column (the map moves a column sideways by a pixel or two at most) says so
    cols = np.arange(map_u.shape[1], dtype=np.float64)
    _, col_hi, col_ok = _v_bounds(a, volume.shape, cols)
    mv = np.asarray(map_v, dtype=np.float32)
    reach = np.where(col_ok, col_hi, np.inf) - 4.0
    if not (mv.max(axis=0) > reach).any():
        return mv
    # only the rows that reach that deep (the image's bottom) are looked at point by point
    r0 = int(np.argmax(mv.max(axis=1) > reach.min()))
    if kernel.check_engine(engine) == "fast":
        out = np.empty(mv.shape, np.float32)
        out[:r0] = mv[:r0]  # rows above r0 as they are
        mu = np.ascontiguousarray(map_u[r0:], dtype=np.float32)
        kernel.fold_rows(a, volume.shape, mu, np.ascontiguousarray(mv[r0:]), FOLD_MARGIN_PX,
                         out[r0:])  # fmt: skip
        return out
    u = np.asarray(map_u[r0:], dtype=np.float64)
    v = np.asarray(mv[r0:], dtype=np.float64)
    lo, hi, ok = _v_bounds(a, volume.shape, u)
    last = hi - FOLD_MARGIN_PX
    fold = ok & (v > last)
    if not fold.any():
        return mv
    out = np.array(mv)
    top = np.maximum(lo, 0.0) + FOLD_MARGIN_PX
    out[r0:][fold] = np.clip(2.0 * last[fold] - v[fold], top[fold], last[fold])
    return out


def _v_bounds(a: np.ndarray, shape, u: np.ndarray):
    """(lo, hi, ok): the plane rows v inside the grid at column(s) u lie in [lo, hi] (ok
    False: no v is, the column passes beside the volume)."""
    lo = np.full(u.shape, -np.inf)
    hi = np.full(u.shape, np.inf)
    ok = np.ones(u.shape, dtype=bool)
    for i, n in enumerate(shape):
        rest = a[i, 0] * u + a[i, 3]  # index i = rest + a[i, 1] v must lie in [0, n - 1]
        k = a[i, 1]
        if abs(k) < 1e-12:
            ok &= (rest >= 0.0) & (rest <= n - 1)
            continue
        b0, b1 = (0.0 - rest) / k, (n - 1 - rest) / k
        lo = np.maximum(lo, np.minimum(b0, b1))
        hi = np.minimum(hi, np.maximum(b0, b1))
    return lo, hi, ok & (hi >= lo)
