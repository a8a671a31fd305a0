"""The PSF of the render-time image (docs/image-engine.md §2d stage 3) on the compiled
kernels (firmware/render/husp_psf.c): the kernels in space of what the numpy reference,
husp.scanner.synthesis.point_spread, applies in frequency, as two 1-D passes.

- Axial: the reference's scipy Gaussian filter, the same taps (a sampled Gaussian of
  radius int(4 sigma + 0.5), summing to 1) and the same edge (reflected, the edge row
  repeated).
- Lateral: the reference multiplies each row's spectrum by c exp(-2 (pi sigma k)^2)
  (c the energy normalisation, both axes' factor) over its FFT's frequencies k in
  [-1/2, 1/2): the taps in space are c times the integral of that over [-1/2, 1/2]
  against cos(2 pi k x). For sigma >= GAUSS_SIGMA_PX the spectrum is ~0 at 1/2 (below
  e^-19) and that is the sampled Gaussian c / (sqrt(2 pi) sigma) exp(-x^2 / 2 sigma^2), cut
  at TAIL_SIGMAS sigma (the cut-off tails weigh under 6e-7 of the kernel); a narrower
  row's spectrum is cut at 1/2, its taps are integrated numerically (Gauss-Legendre) and
  their tails, decaying as 1/x^2 with alternating signs, are kept to the reference's own
  padding. Each row is padded as the reference pads it for its FFT (mirrored, numpy's
  "reflect", into one period, repeated: its convolution is circular), so a kernel wider
  than the padding reads what the reference's reads.
The noise's lateral kernel is built the same way, one for every row. `rows_gaussian` is the
muscle's correlation along the rows (scipy's gaussian_filter1d): the compiled sums, or an
FFT for a wide kernel.

The lateral pass is a sum over taps only where that is cheaper than the reference's
three FFTs a row: a tap costs one pass over the image (about 0.12 ms CPU at 604 x 477 on the
project machine, SSE2), the FFTs about as much as LATERAL_FFT_TAPS of them; a wide, defocused
beam (a deep or zoomed view) goes by FFT, with its spectra made once a beam (cached: the
exponentials of the reference cost as much as a transform). Not a recursive Gaussian: its
errors of ~1e-3 of the kernel, at a speckle null, move a pixel by several grey levels; the
direct taps agree with the FFT to float rounding.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
from scipy import fft as sfft

from husp.cases import bands, kernel

#: from this sigma (pixels) on, a row's lateral kernel is the sampled Gaussian
GAUSS_SIGMA_PX = 2.0
#: a sampled Gaussian row kernel's radius, in sigmas
TAIL_SIGMAS = 5.0
#: the lateral pass by FFT when the sums would take more taps than this a row (the echo's
#: and the noise's kernels together, on average)
LATERAL_FFT_TAPS = 40
#: a symmetric row kernel of more than this radius (pixels) goes by FFT (rows_gaussian):
#: measured at 600 x 604 px, radius 43 by sums 5.4 ms CPU against 4.7, radius 86 9.4 / 4.9
ROW_FFT_RADIUS = 32
_QUADRATURE = np.polynomial.legendre.leggauss(256)
_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 8  # the taps of the last few beams (a knob turned back and forth)


def axial_taps(sigma: float) -> np.ndarray:
    """scipy.ndimage.gaussian_filter1d's kernel (truncate 4): its centre and one side."""
    radius = int(4.0 * float(sigma) + 0.5)
    x = np.arange(radius + 1, dtype=np.float64)
    phi = np.exp(-0.5 / (float(sigma) ** 2) * x * x)
    return (phi / (2.0 * phi.sum() - phi[0])).astype(np.float32)


def coherent_axial_taps(sigma: float, sig_ax: float) -> np.ndarray:
    """axial_taps(sigma) scaled so that, through the lateral pass (whose scale holds the
    echoes' axial normalisation at `sig_ax`), a field keeps unit energy at its own sigma."""
    ratio = math.sqrt(float(sigma) / float(sig_ax))  # sqrt(2 sqrt(pi) sigma), over sig_ax's
    return (axial_taps(sigma) * ratio).astype(np.float32)


def spectrum_taps(sigma: np.ndarray, scale: np.ndarray, pad: int) -> tuple[np.ndarray, np.ndarray]:
    """((H, K) float32 taps, (H,) int32 radii): in space, the kernels whose spectra are
    scale exp(-2 (pi sigma k)^2) on k in [-1/2, 1/2] (one a row); a narrow row's kept to
    the reference's padding `pad`."""
    sig = np.asarray(sigma, dtype=np.float64).reshape(-1)
    c = np.asarray(scale, dtype=np.float64).reshape(-1)
    wide = sig >= GAUSS_SIGMA_PX
    radius = np.full(sig.size, pad, dtype=np.int32)
    radius[wide] = np.ceil(TAIL_SIGMAS * sig[wide]).astype(np.int32)
    x = np.arange(int(radius.max(initial=0)) + 1, dtype=np.float64)
    taps = np.zeros((sig.size, x.size), dtype=np.float64)
    s = sig[wide][:, None]
    taps[wide] = (c[wide] / (math.sqrt(2.0 * math.pi)))[:, None] / s * np.exp(-0.5 * (x / s) ** 2)
    narrow = ~wide
    if narrow.any():
        nodes, weights = _QUADRATURE  # on [-1, 1]: k = (node + 1) / 4 on [0, 1/2]
        k = (nodes + 1.0) * 0.25
        g = np.exp(-2.0 * (np.pi * sig[narrow][:, None] * k[None, :]) ** 2) * (weights * 0.25)
        taps[narrow] = 2.0 * (g @ np.cos(2.0 * np.pi * k[:, None] * x[None, :]))
        taps[narrow] *= c[narrow][:, None]
    taps[x[None, :] > radius[:, None]] = 0.0
    return taps.astype(np.float32), radius


def _taps_for(sig_ax: float, sig: np.ndarray, sig_noise: float, pad: int, n: int):
    """The kernels of one beam on one view: axial taps, the lateral taps and radii, the
    noise's taps, and the lateral spectra (the reference's, on n frequencies: made when
    first asked for). Cached: they change only with the frequency, focus, depth or zoom."""
    key = (float(sig_ax), np.asarray(sig, dtype=np.float64).tobytes(), float(sig_noise), pad, n)
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    norm_ax = math.sqrt(2.0 * math.sqrt(math.pi) * sig_ax)
    sig = np.asarray(sig, dtype=np.float64)
    scale = norm_ax * np.sqrt(2.0 * np.sqrt(np.pi) * sig)
    scale_noise = norm_ax * math.sqrt(2.0 * math.sqrt(math.pi) * sig_noise)
    lat_t, lat_r = spectrum_taps(sig, scale, pad)
    noise = spectrum_taps(np.array([sig_noise]), np.array([scale_noise]), pad)
    hit = {
        "axial": axial_taps(sig_ax),
        "lateral": lat_t,
        "radius": lat_r,
        "noise": noise[0][0, : int(noise[1][0]) + 1],
        "sig": sig,
        "scale": scale,
        "sig_noise": sig_noise,
        "scale_noise": scale_noise,
    }
    _CACHE[key] = hit
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return hit


def _spectra(kernels: dict, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The reference's lateral gains on n frequencies (H, n) and the noise's (n,)."""
    if "gain" not in kernels:
        k = sfft.fftfreq(n)
        sig = kernels["sig"]
        gain = np.exp(-2.0 * (np.pi * sig[:, None] * k[None, :]) ** 2)
        gain *= kernels["scale"][:, None]
        gn = np.exp(-2.0 * (np.pi * kernels["sig_noise"] * k) ** 2) * kernels["scale_noise"]
        kernels["gain"], kernels["gain_noise"] = gain.astype(np.float32), gn.astype(np.float32)
    return kernels["gain"], kernels["gain_noise"]


def supports(width: int, pad: int) -> bool:
    """Whether the compiled passes give the reference's image: the reference mirrors a row
    only when its padding is shorter than the row (else it wraps it)."""
    return pad < width


def point_spread(
    field: np.ndarray,
    sig_ax: float,
    sig: np.ndarray,
    sig_noise: float,
    pad: int,
    noise: np.ndarray | None = None,
    coherent: tuple[np.ndarray, float] | None = None,
) -> np.ndarray:
    """synthesis.point_spread's image on the compiled passes: axial (echo and noise), then
    lateral a row, the noise's kernel added (`pad` the reference's padding, which bounds
    the kernels; `supports`): by the sums, or by FFT where that costs less. `coherent`:
    (a field, its axial sigma): through an axial pass of its own (energy-normalised at its
    sigma), added before the lateral pass, which it shares."""
    h, w = field.shape
    n = sfft.next_fast_len(w + 2 * pad)
    kern = _taps_for(sig_ax, sig, sig_noise, pad, n)
    images = [np.ascontiguousarray(field, dtype=np.complex64)]
    if noise is not None:
        images.append(np.ascontiguousarray(noise, dtype=np.complex64))
    ax = kernel.psf_axial(images, kern["axial"])
    if coherent is not None:
        taps_c = coherent_axial_taps(coherent[1], sig_ax)
        c = coherent[0]
        if not np.iscomplexobj(c) and w % 2 == 0:
            # a real field (the interfaces' echo has no phase): the axial pass is one column
            # at a time, so its floats go as pairs of a complex image half as wide, half
            # the pass
            c = np.ascontiguousarray(c, dtype=np.float32).view(np.complex64)
            ax[0].real += kernel.psf_axial([c], taps_c)[0].view(np.float32)
        else:
            ax[0] += kernel.psf_axial([np.ascontiguousarray(c, dtype=np.complex64)], taps_c)[0]
    taps = float(np.mean(kern["radius"])) + 1.0 + (kern["noise"].size if noise is not None else 0)
    if taps <= LATERAL_FFT_TAPS:
        return kernel.psf_lateral(ax[0], kern["lateral"], kern["radius"], pad, n,
                                  ax[1] if noise is not None else None,
                                  kern["noise"])  # fmt: skip
    gain, gain_noise = _spectra(kern, n)
    return _lateral_by_fft(ax[0], gain, pad, n, None if noise is None else (ax[1], gain_noise))


def _lateral_by_fft(
    image: np.ndarray,
    gain: np.ndarray,
    pad: int,
    n: int,
    noise: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """The lateral pass by FFT, the reference's: each row padded (mirrored) to n, its
    spectrum times its row's `gain` (H, n) (plus the `noise` image's times the noise's one
    gain (n,)), back, the row's own columns kept. In bands of rows over both cores
    (husp.cases.bands), each band's padding, transforms and product its own: a row's
    transform is the same whichever rows go with it."""
    h, w = image.shape
    out = np.empty((h, w), np.complex64)

    def spectrum(x: np.ndarray) -> np.ndarray:
        row = np.pad(x, ((0, 0), (pad, n - w - pad)), mode="reflect")
        return sfft.fft(row, axis=1, workers=1)

    def band(r0: int, r1: int) -> None:
        spec = spectrum(image[r0:r1])
        spec *= gain[r0:r1] if gain.ndim == 2 else gain[None, :]
        if noise is not None:
            spec += spectrum(noise[0][r0:r1]) * noise[1][None, :]
        out[r0:r1] = sfft.ifft(spec, axis=1, workers=1)[:, pad : pad + w]

    bands.run(band, h, h * n)
    return out


def noise_spread(
    noise: np.ndarray, sig_ax: float, sig: np.ndarray, sig_noise: float, pad: int
) -> np.ndarray:
    """synthesis.noise_spread on the compiled passes (the noise's one kernel: by the sums,
    or by FFT where that costs less)."""
    h, w = noise.shape
    n = sfft.next_fast_len(w + 2 * pad)
    kern = _taps_for(sig_ax, sig, sig_noise, pad, n)
    (ax,) = kernel.psf_axial([np.ascontiguousarray(noise, dtype=np.complex64)], kern["axial"])
    nt = kern["noise"]
    if nt.size <= LATERAL_FFT_TAPS:
        rows = np.ascontiguousarray(np.broadcast_to(nt, (h, nt.size)))
        return kernel.psf_lateral(ax, rows, np.full(h, nt.size - 1, np.int32), pad, n)
    _, gain_noise = _spectra(kern, n)
    return _lateral_by_fft(ax, gain_noise, pad, n)


def rows_gaussian(image: np.ndarray, half_taps: np.ndarray) -> np.ndarray:
    """Each row of `image` ((H, W) complex64) through the symmetric kernel `half_taps` (its
    centre and one side, axial_taps'), its edges reflected with the edge sample repeated
    (scipy.ndimage's "reflect", numpy.pad's "symmetric"): scipy's gaussian_filter1d along
    the rows, to float rounding. A kernel up to ROW_FFT_RADIUS by the compiled sums
    (kernel.psf_rows), a wider one (the muscle's correlation at a zoomed view: radius 86)
    by FFT, in bands of rows: the padded row's linear convolution with the kernel, taken
    where it does not wrap."""
    r = len(half_taps) - 1
    h, w = image.shape
    if r <= ROW_FFT_RADIUS:
        return kernel.psf_rows(image, half_taps)
    n = sfft.next_fast_len(w + 2 * r)
    full = np.concatenate([half_taps[:0:-1], half_taps]).astype(np.float32)
    spectrum = sfft.fft(full, n).astype(np.complex64)
    out = np.empty((h, w), np.complex64)

    def band(r0: int, r1: int) -> None:
        padded = np.pad(image[r0:r1], ((0, 0), (r, r)), mode="symmetric")
        spec = sfft.fft(padded, n, axis=1, workers=1)
        spec *= spectrum
        # output j is the convolution at 2 r + j of the padded row: no wrap below n
        out[r0:r1] = sfft.ifft(spec, axis=1, workers=1)[:, 2 * r : 2 * r + w]

    bands.run(band, h, h * n)
    return out
