"""Seeded complex noise that stays put: the tissue's scatterers, and the receiver's noise.

The scatterers are a hashed lattice in the recording frame (docs/image-engine.md §2d): the
lattice point nearest a pixel's position (spacing `lattice_mm`) gives, by an integer hash
of its three indices and the seed, one circular complex Gaussian value of unit power. The
value belongs to the point in the tissue, not to the pixel, so a probe that moves by a
fraction of a resolution cell sees the same speckle moved with the tissue, and the same
pose always gives the same pixels. Nothing is stored: a case of any size costs nothing.

The hash is murmur3's 32-bit finaliser (fmix32) over the indices mixed with odd constants;
the value's two parts come from the bytes of two rounds of it (gaussian_from_hash).

Two engines compute the same values (docs/image-engine.md §2b, §2d): 'fast', the compiled
kernel firmware/render/husp_synth.c (bands of rows over two threads, it releases the GIL),
and 'reference', the numpy code here; they agree within float rounding (1e-5).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from husp.cases import kernel

_K = (np.uint32(0x9E3779B1), np.uint32(0x85EBCA77), np.uint32(0xC2B2AE3D), np.uint32(0x27D4EB2F))


def fmix32(h: np.ndarray) -> np.ndarray:
    """murmur3's finaliser, in place on a uint32 array (returns it)."""
    h ^= h >> np.uint32(16)
    h *= np.uint32(0x85EBCA6B)
    h ^= h >> np.uint32(13)
    h *= np.uint32(0xC2B2AE35)
    h ^= h >> np.uint32(16)
    return h


def hash3(i: np.ndarray, j: np.ndarray, k: np.ndarray, seed: int) -> np.ndarray:
    """A uint32 hash of integer lattice indices (any integer dtype; wrapped to 32 bits)."""
    i, j, k = (np.atleast_1d(x) for x in np.broadcast_arrays(i, j, k))
    h = i.astype(np.uint32) * _K[0]
    h ^= fmix32(j.astype(np.uint32) * _K[1] + np.uint32(seed & 0xFFFFFFFF))
    h = fmix32(h)
    h ^= k.astype(np.uint32) * _K[2]
    return fmix32(h)


_BYTE_SD = float(np.sqrt(4 * (256**2 - 1) / 12.0))  # SD of a sum of four uniform bytes


def _byte_sum(h: np.ndarray) -> np.ndarray:
    b = np.uint32(0xFF)
    total = (h & b) + ((h >> np.uint32(8)) & b) + ((h >> np.uint32(16)) & b) + (h >> np.uint32(24))
    return total.astype(np.float32)


def gaussian_from_hash(h: np.ndarray) -> np.ndarray:
    """Unit-power circular complex values (complex64), one per hash, near-Gaussian: each
    part the sum of four uniform bytes (of h, and of fmix32(h ^ K3)), centred and scaled
    (Irwin-Hall: kurtosis 2.7 against 3; the eight corners a pixel interpolates and the
    PSF's sum over many pixels make the speckle Gaussian). No logarithm or sine: the
    compiled kernel makes one in a few integer operations."""
    scale = np.float32(np.sqrt(0.5) / _BYTE_SD)
    out = np.empty(h.shape, np.complex64)
    out.real = (_byte_sum(h) - np.float32(510.0)) * scale
    out.imag = (_byte_sum(fmix32(h ^ _K[3])) - np.float32(510.0)) * scale
    return out


_POOL = ThreadPoolExecutor(2, thread_name_prefix="speckle")


def _fast(fill, width: int, height: int) -> np.ndarray:
    """`fill(row0, rows, out)` over two bands of rows."""
    out = np.empty((height, width), np.complex64)
    mid = height // 2
    # the second band on the pool, the first in the calling thread (one hand-off)
    second = _POOL.submit(fill, mid, height - mid, out[mid:])
    fill(0, mid, out[:mid])
    second.result()
    return out


def tissue_speckle(
    index_affine: np.ndarray,
    width: int,
    height: int,
    seed: int,
    engine: str | None = None,
    at: tuple[np.ndarray, np.ndarray] | None = None,
):
    """(height, width) complex64: the scatterers on the lattice of integer indices, one
    value a point, trilinearly interpolated at each pixel's fractional index
    `index_affine` @ (u, v, 1) (3x4; the case's voxel grid: the build-time synthesis's
    scatterers lay on it too), of unit power at every pixel: `lattice_power` gives what
    the PSF makes of it. `at`: (u, v) per pixel ((height, width) each), the plane's point
    each pixel shows (the compressed and pulsing tissue's sampling map, husp.tissue.deform):
    the lattice is hashed on the tissue's own coordinate, so the speckle moves with it; a
    point that is not finite has no scatterer (0). None: the pixel's own place."""
    a = np.asarray(index_affine, dtype=np.float64)
    if at is not None:
        mu = np.ascontiguousarray(at[0], dtype=np.float32)
        mv = np.ascontiguousarray(at[1], dtype=np.float32)
        if mu.shape != (height, width) or mv.shape != (height, width):
            raise ValueError(f"at: two ({height}, {width}) maps, not {mu.shape}, {mv.shape}")
    fast = kernel.check_engine(engine) == "fast"
    if fast and at is None:
        return _fast(lambda r0, n, o: kernel.synth_speckle(a, width, r0, n, seed, o), width,
                     height)  # fmt: skip
    if fast:
        return _fast(lambda r0, n, o: kernel.synth_speckle_at(a, mu[r0 : r0 + n],
                     mv[r0 : r0 + n], seed, o), width, height)  # fmt: skip
    if at is None:
        u = np.arange(width, dtype=np.float64)[None, :]
        v = np.arange(height, dtype=np.float64)[:, None]
    else:
        finite = np.isfinite(mu) & np.isfinite(mv)
        u = np.where(finite, mu, 0.0).astype(np.float64)
        v = np.where(finite, mv, 0.0).astype(np.float64)
    base, frac = [], []
    for d in range(3):
        x = a[d, 0] * u + a[d, 1] * v + a[d, 3]
        f = np.floor(x)
        base.append(f.astype(np.int64))
        frac.append((x - f).astype(np.float32))
    out = np.zeros((height, width), np.complex64)
    # each pixel's variance is the sum of its weights squared, prod_d (f^2 + (1 - f)^2):
    # divided out, so that the power does not depend on where the plane cuts the lattice
    # (a probe moved by half a voxel would otherwise dim the speckle by up to 6 dB)
    var = np.ones((height, width), np.float32)
    for f in frac:
        var *= f * f + (np.float32(1.0) - f) ** 2
    for corner in range(8):
        bits = [(corner >> d) & 1 for d in range(3)]
        wgt = np.ones((height, width), np.float32)
        for d in range(3):
            wgt *= frac[d] if bits[d] else (np.float32(1.0) - frac[d])
        h = hash3(base[0] + bits[0], base[1] + bits[1], base[2] + bits[2], seed)
        out += gaussian_from_hash(h) * wgt
    out *= np.float32(1.0) / np.sqrt(var)
    if at is not None:
        out[~finite] = 0.0
    return out


_POWERS: OrderedDict = OrderedDict()
_POWERS_LOCK = threading.Lock()
_KEPT_POWERS = 16  # a frame asks for ~6 (the rows' sigmas on a few lattices): kept a view


def lattice_power(sigma_px: np.ndarray, px_per_cell: float) -> np.ndarray:
    """`lattice_power_of`, kept for the last few (sigmas, spacing): a frame's plane moves,
    its sigmas and lattice spacings stay until the console changes (a read-only array)."""
    sig = np.ascontiguousarray(np.atleast_1d(np.asarray(sigma_px, dtype=np.float64)))
    key = (sig.tobytes(), float(px_per_cell))
    with _POWERS_LOCK:
        hit = _POWERS.get(key)
    if hit is None:
        hit = lattice_power_of(sig, px_per_cell)
        hit.flags.writeable = False
        with _POWERS_LOCK:
            _POWERS[key] = hit
            while len(_POWERS) > _KEPT_POWERS:
                _POWERS.popitem(last=False)
    return hit


def lattice_power_of(sigma_px: np.ndarray, px_per_cell: float) -> np.ndarray:
    """The power of the interpolated lattice (spacing `px_per_cell` pixels, one dimension)
    after an energy-normalised Gaussian of `sigma_px`: sum_d exp(-d^2 / 4 sigma^2) R(d), R
    the stationary autocorrelation of linear interpolation of white values (the tent's
    autocorrelation over the spacing, over its mean 2/3: the field is normalised to unit
    power at every pixel). -> 1 for a narrow PSF, 3/2 the spacing for a wide one."""
    r = max(float(px_per_cell), 1e-6)
    sig = np.atleast_1d(np.asarray(sigma_px, dtype=np.float64))
    n = int(np.ceil(2.0 * r)) + 1
    d = np.arange(-n, n + 1, dtype=np.float64)
    x = np.abs(d) / r
    ac = np.where(x <= 1, 2 / 3 - x**2 + 0.5 * x**3, np.where(x <= 2, (2 - x) ** 3 / 6, 0.0))
    return np.exp(-(d[None, :] ** 2) / (4.0 * sig[:, None] ** 2)) @ ac * 1.5


def screen_noise(width: int, height: int, seed: int, engine: str | None = None) -> np.ndarray:
    """(height, width) complex64 unit-power noise fixed to the pixels (the receiver's: it
    does not move with the tissue): lattice point (u, v, 0), not interpolated."""
    if kernel.check_engine(engine) == "fast":
        return _fast(lambda r0, n, o: kernel.synth_noise(width, r0, n, seed, o), width, height)
    u = np.arange(width, dtype=np.int64)[None, :]
    v = np.arange(height, dtype=np.int64)[:, None]
    return gaussian_from_hash(hash3(u, v, np.zeros((1, 1), np.int64), seed))
