"""The receiver's noise of the render-time image (docs/image-engine.md §2d stages 2-3):
circular complex Gaussian noise fixed to the screen (it does not move with the tissue),
band-limited axially as the echoes (the beam's axial Gaussian) and laterally over the
focal width at every depth (each line's noise comes from its own sub-aperture's
channels), redrawn every 1/30 s of scan time.

One period of it is made per view and beam: white hashed values the size of the view
(husp.scanner.speckle.screen_noise) through the two Gaussians by FFT, circular on both
axes, so that the period has no seam. A frame shows that period shifted (circularly) by
an offset hashed from the frame's number and the seed: to the eye and to every statistic
of one frame a fresh draw (the same spectrum, the same power at every pixel, no value
repeated within the frame), at the cost of one add a frame. Filtering a new white draw
every frame, as before, cost 10-16 ms CPU (the lateral kernel is ~35 taps at the focal
width); the period costs that once per view and beam (a new frequency, depth or zoom).

The spectrum is the reference PSF's for the noise (husp.scanner.synthesis.noise_spread):
axially the spectrum of its sampled Gaussian (scipy's taps) times the energy
normalisation, laterally its c exp(-2 (pi sigma k)^2), so the band-limited noise has the
same power and autocorrelation as there (tests/test_scanner_receiver_noise.py).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict

import numpy as np
from scipy import fft as sfft

from husp.scanner import banded, speckle

#: the periods of the last few views and beams kept (a knob turned back and forth)
KEPT_PERIODS = 4
_OFFSET_SALT = 0x5EED0FF5


def axial_gain(sigma_px: float, n: int) -> np.ndarray:
    """(n,) the spectrum, on n circular frequencies, of scipy.ndimage.gaussian_filter1d's
    kernel of `sigma_px` (truncate 4: the reference's axial taps) times the energy
    normalisation sqrt(2 sqrt(pi) sigma)."""
    radius = int(4.0 * float(sigma_px) + 0.5)
    x = np.arange(radius + 1, dtype=np.float64)
    phi = np.exp(-0.5 / float(sigma_px) ** 2 * x * x)
    phi /= 2.0 * phi.sum() - phi[0]
    k = sfft.fftfreq(n)
    gain = phi[0] + 2.0 * (phi[1:, None] * np.cos(2.0 * np.pi * x[1:, None] * k[None, :])).sum(0)
    return gain * math.sqrt(2.0 * math.sqrt(math.pi) * float(sigma_px))


def lateral_gain(sigma_px: float, n: int) -> np.ndarray:
    """(n,) the reference's lateral spectrum of the noise: an energy-normalised Gaussian."""
    k = sfft.fftfreq(n)
    s = float(sigma_px)
    return np.exp(-2.0 * (np.pi * s * k) ** 2) * math.sqrt(2.0 * math.sqrt(math.pi) * s)


def band_limit(white: np.ndarray, sig_ax: float, sig_lat: float) -> np.ndarray:
    """(H, W) complex64: `white` through the axial and lateral Gaussians (sigmas in
    pixels), circularly on both axes."""
    h, w = white.shape
    spec = sfft.fft2(np.asarray(white, dtype=np.complex64), workers=2)
    spec *= axial_gain(sig_ax, h).astype(np.float32)[:, None]
    spec *= lateral_gain(sig_lat, w).astype(np.float32)[None, :]
    return sfft.ifft2(spec, workers=2).astype(np.complex64)


def period(
    width: int, height: int, sig_ax: float, sig_lat: float, seed: int, engine: str | None = None
) -> np.ndarray:
    """(height, width) complex64: one period of the band-limited noise, the unit-power
    white values of `seed` (speckle.screen_noise) through `band_limit`."""
    return band_limit(speckle.screen_noise(width, height, seed, engine), sig_ax, sig_lat)


def frame_offset(frame: int, seed: int, width: int, height: int) -> tuple[int, int]:
    """(rows, columns) the period is shifted by in frame number `frame`."""
    h = int(speckle.hash3(np.int64(frame), np.int64(seed), np.int64(0), _OFFSET_SALT)[0])
    h2 = int(speckle.fmix32(np.array([h ^ 0x27D4EB2F], np.uint32))[0])
    return h % max(height, 1), h2 % max(width, 1)


class ReceiverNoise:
    """The receiver noise of a scanner: `frame(...)` gives a frame's noise; the periods of
    the last KEPT_PERIODS views and beams are kept (thread-safe: the server renders on a
    pool)."""

    def __init__(self, engine: str | None = None):
        self.engine = engine
        self._periods: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def _period(self, width: int, height: int, sig_ax: float, sig_lat: float, seed: int):
        key = (width, height, float(sig_ax), float(sig_lat), int(seed))
        with self._lock:
            hit = self._periods.get(key)
            if hit is not None:
                self._periods.move_to_end(key)
                return hit
        made = period(width, height, sig_ax, sig_lat, seed, self.engine)
        with self._lock:
            self._periods[key] = made
            while len(self._periods) > KEPT_PERIODS:
                self._periods.popitem(last=False)
        return made

    def frame(
        self,
        width: int,
        height: int,
        sig_ax: float,
        sig_lat: float,
        seed: int,
        frame: int,
        amplitude: float = 1.0,
    ) -> np.ndarray:
        """(height, width) complex64: frame number `frame`'s noise of `amplitude` (its
        RMS per pixel, before the band-limiting's energy normalisation: as the reference's
        white noise times the amplitude through noise_spread)."""
        if width < 1 or height < 1:
            raise ValueError(f"receiver noise of {width} x {height} pixels")
        p = self._period(width, height, sig_ax, sig_lat, seed)
        dy, dx = frame_offset(frame, seed, width, height)
        # the period shifted circularly (np.roll by -dy, -dx), scaled: four blocks
        out = np.empty((height, width), np.complex64)
        a, h1, w1 = np.float32(amplitude), height - dy, width - dx
        np.multiply(p[dy:, dx:], a, out=out[:h1, :w1])
        np.multiply(p[dy:, :dx], a, out=out[:h1, w1:])
        np.multiply(p[:dy, dx:], a, out=out[h1:, :w1])
        np.multiply(p[:dy, :dx], a, out=out[h1:, w1:])
        return out

    def added_to(
        self,
        field: np.ndarray,
        sig_ax: float,
        sig_lat: float,
        seed: int,
        frame: int,
        amplitude: float = 1.0,
    ) -> np.ndarray:
        """field + self.frame(...) of the field's size, a new image (the same values), in
        bands of rows over both cores (husp.scanner.banded): the kept field is left as it
        was."""
        height, width = field.shape
        if width < 1 or height < 1:
            raise ValueError(f"receiver noise of {width} x {height} pixels")
        p = self._period(width, height, sig_ax, sig_lat, seed)
        dy, dx = frame_offset(frame, seed, width, height)
        return banded.add_rolled(field, p, dy, dx, amplitude)
