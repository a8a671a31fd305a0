"""Sample a volume on an image plane: the image a probe at any pose would show.

Output pixel (column u, row v) lies at ``image_to_recording · (u, v, 0, 1)`` in the
recording frame; the volume's recording->index matrix turns that into a fractional voxel
index, so the whole plane is one affine map A (3x4) from (u, v) to voxel indices:

    index(u, v) = A[:, 0]·u + A[:, 1]·v + A[:, 3]

scipy.ndimage.affine_transform evaluates it in C (no coordinate array is built), walking
the output along whichever image axis steps through the volume's memory more closely, with
trilinear (order=1, for intensities) or nearest (order=0, for label volumes) sampling and
mode='constant': pixels outside the volume get `fill`. Integer outputs are rounded.

ndimage releases the GIL, so a large plane is cut into bands of output rows resliced on a
small thread pool, one band a core: about twice as fast on the two-core machines this runs
on (a band's offset is the plane's origin moved down to its first row; the samples are the
same up to the last bit of rounding).

Two engines compute the same samples (docs/image-engine.md §2b): 'fast', the compiled
kernel of firmware/render/ (husp.cases.kernel), for uint8/uint16 volumes, and 'reference',
scipy.ndimage as described above. The default is 'fast' where it is built.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from husp.cases import bands, kernel
from husp.cases.volume import Volume


def plane_to_index(volume: Volume, image_to_recording: np.ndarray) -> np.ndarray:
    """A (3x4): output pixel (u, v, 0, 1) -> fractional voxel index (i, j, k)."""
    return (volume.recording_to_index() @ np.asarray(image_to_recording, dtype=np.float64))[:3]


def reslice(
    volume: Volume,
    image_to_recording: np.ndarray,
    width: int,
    height: int,
    order: int = 1,
    fill: float = 0,
    engine: str | None = None,
) -> np.ndarray:
    """The (height, width) image on the plane, in the volume's dtype. `engine`: 'fast'
    (compiled), 'reference' (scipy) or None (fast where built)."""
    if order not in (0, 1):
        raise ValueError("order must be 0 (nearest) or 1 (trilinear)")
    engine = kernel.check_engine(engine)
    a = plane_to_index(volume, image_to_recording)
    data = volume.data
    by_rows = walks_rows(data, a)
    if engine == "fast" and kernel.reslice_supports(data) and _fits(fill, data.dtype):
        return _reslice_fast(data, a, int(width), int(height), order, int(fill), not by_rows)
    first, second = (1, 0) if by_rows else (0, 1)  # output index (first, second, 0)
    matrix = np.stack([a[:, first], a[:, second], np.zeros(3)], axis=1)
    shape = (int(height), int(width), 1) if by_rows else (int(width), int(height), 1)

    def band(start: int, stop: int) -> np.ndarray:
        return ndimage.affine_transform(
            data,
            matrix,
            offset=a[:, 3] + a[:, first] * start,
            output_shape=(stop - start, shape[1], 1),
            order=order,
            mode="constant",
            cval=fill,
            prefilter=False,
        )[..., 0]

    parts = bands.run(band, shape[0], shape[0] * shape[1])
    out = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=0)
    return out if by_rows else np.ascontiguousarray(out.T)


def walks_rows(data: np.ndarray, a: np.ndarray) -> bool:
    """Whether the reslice walks the output along its rows (else down its columns) for the
    plane a (plane_to_index): so that its fastest axis moves through memory in the smallest
    steps (e.g. down the beam, when depth runs along the volume's contiguous axis): the same
    samples, fewer cache misses."""
    strides = np.abs(np.asarray(data.strides, dtype=np.float64))
    cost_u, cost_v = (float(np.abs(a[:, i]) @ strides) for i in (0, 1))
    return cost_u <= cost_v


def _fits(fill: float, dtype: np.dtype) -> bool:
    info = np.iinfo(dtype)
    return float(fill).is_integer() and info.min <= fill <= info.max


def _reslice_fast(data, a, width: int, height: int, order: int, fill: int, inner_v: bool):
    """The compiled kernel, bands of rows over the pool (it releases the GIL)."""
    out = np.empty((height, width), dtype=data.dtype)

    def band(start: int, stop: int) -> None:
        kernel.reslice_band(data, a, width, start, stop - start, order, fill, inner_v,
                            out[start:stop])  # fmt: skip

    bands.run(band, height, width * height)
    return out
