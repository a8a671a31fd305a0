"""Anisotropy: fibrous tissue is bright only when the beam meets its fibres at a right angle.

Tendon (and, less so, nerve and muscle) reflects the beam off its parallel fibres like a
bundle of thin mirrors: the echo comes back to the probe when the beam is perpendicular to
the fibres and falls off steeply as it leaves perpendicular -- ex vivo, tendon went
isoechoic to muscle 2-7 deg off perpendicular and hypoechoic beyond (Crass et al.,
Radiology 1988;167:499, via the project's msk-reference §1). Nerves are less angle
sensitive, so tilting darkens a tendon first (msk-reference §1 "nerve vs tendon").

Model (docs/image-engine.md §2a). A linear probe's scan lines are parallel, so one beam
direction `d` (the image's depth axis in the recording frame) serves the whole image. A
cylindrical fibre along the unit axis `f` sends the echo straight back when d ⟂ f, so the
angle off perpendicular is

    theta = arcsin |d · f|

and the echo amplitude of the fibrous pixel is scaled by a specular lobe over a diffuse
floor (the lobe shape of PLUS's vtkPlusUsSimulatorAlgo specular term, msk-reference §4):

    g(theta) = k + (1 - k) · exp(-theta² / sigma²),   k = 10^(floor_db / 20)

applied in the log-compressed display as  pixel += (255 / DR) · 20 log10 g,  DR the
volume's display dynamic range. The case's volume is taken to hold the echo at
perpendicular incidence (what the bundled B-mode synthesis makes); the case says which
pixels are fibrous and along which axis with its optional fibre field (case-format.md §5a).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from husp.cases import kernel
from husp.cases.format import Fibres, Structure
from husp.cases.volume import Volume

_LUT_BINS = 2048


@dataclass(frozen=True)
class Lobe:
    sigma_deg: float  # width of the specular lobe
    floor_db: float  # the echo left far off perpendicular, relative to perpendicular


#: Per structure kind. Tendon/ligament: sigma 5 deg puts the tendon at -7 dB at 5 deg and
#: -13 dB (muscle's level: the bundled tendons are 12 dB above muscle) at 7 deg, inside
#: the 2-7 deg of Crass 1988, and -19 dB (hypoechoic) at 10 deg. Nerve and muscle are
#: "less angle sensitive" (msk-reference §1, §3) -- their widths and floors are judgement.
LOBES = {
    "tendon": Lobe(5.0, -20.0),
    "ligament": Lobe(5.0, -20.0),
    "nerve": Lobe(12.0, -9.0),
    "muscle": Lobe(20.0, -6.0),
}


def lobe_gain(theta_rad: np.ndarray, lobe: Lobe) -> np.ndarray:
    """Amplitude factor g(theta) of the specular lobe over its diffuse floor."""
    k = 10.0 ** (lobe.floor_db / 20.0)
    s = np.radians(lobe.sigma_deg)
    return k + (1.0 - k) * np.exp(-((np.asarray(theta_rad) / s) ** 2))


def _clip_labels(a: np.ndarray, hi: int) -> np.ndarray:
    """Label values into 0..hi (hi = the no-lobe entry), in their own dtype."""
    info = np.iinfo(a.dtype)
    lo_ok, hi_ok = info.min >= 0, info.max <= hi
    if lo_ok and hi_ok:
        return a
    return np.clip(a, 0 if not lo_ok else info.min, min(hi, info.max))


class Anisotropy:
    """The render-time anisotropy of one case: its structures (label -> kind) and its fibre
    field, and optionally its label volume (Anisotropy(case.structures, case.fibres,
    labels=case.labels))."""

    def __init__(
        self,
        structures: list[Structure],
        fib: Fibres,
        lobes: dict[str, Lobe] | None = None,
        labels: Volume | None = None,
    ):
        lobes = LOBES if lobes is None else lobes
        # on a fibre grid equal to the label grid, read each pixel's label from the voxel its
        # direction comes from: the lobe and the axis then always belong to one structure
        # (a pixel exactly between two voxels may round either way in the reslice)
        top = max([s.label or 0 for s in structures] + [0])
        none = top + 1  # every label value above the structures' maps here: no lobe
        self.labels = None
        if labels is not None and labels.shape == fib.shape:
            if np.allclose(labels.index_to_recording(), fib.index_to_recording, atol=1e-9):
                self.labels = labels.data
                flat = _clip_labels(np.ascontiguousarray(labels.data).reshape(-1), none)
                self._label_flat = np.concatenate([flat, np.zeros(1, flat.dtype)])
        self.direction = fib.direction
        rows = np.ascontiguousarray(fib.direction).reshape(-1, 3)
        self._direction_rows = np.concatenate([rows, np.zeros((1, 3), np.int8)])
        self.recording_to_fibre = np.linalg.inv(fib.index_to_recording)
        self.grey_per_db = 255.0 / fib.dynamic_range_db
        self.sigma = np.zeros(none + 1)  # per label value; 0 = not anisotropic
        self.floor = np.ones(none + 1)
        for s in structures:
            if s.label and s.kind in lobes:
                self.sigma[s.label] = np.radians(lobes[s.kind].sigma_deg)
                self.floor[s.label] = 10.0 ** (lobes[s.kind].floor_db / 20.0)
        self.active = self.sigma > 0
        # the grey-level change per label and |d·f| (= sin theta), tabulated: the per-frame
        # work is then a gather, not arcsin/exp/log10 per pixel (0.03 deg steps near 0)
        sin_t = np.linspace(0.0, 1.0, _LUT_BINS)
        theta = np.arcsin(sin_t)[None, :]
        sig = np.where(self.active, self.sigma, 1.0)[:, None]
        g = self.floor[:, None] + (1.0 - self.floor[:, None]) * np.exp(-((theta / sig) ** 2))
        self.grey_lut = (self.grey_per_db * 20.0 * np.log10(g)).astype(np.float32)
        self.grey_lut[~self.active] = 0.0
        self._c: kernel.CAnisotropy | None = None

    def _kernel_setup(self) -> kernel.CAnisotropy | None:
        """The compiled kernel's view of this model (None where it cannot run: labels wider
        than 8 bits). The arrays it points into are kept alive by self."""
        if self._c is None:
            if self.active.size > 256 or self.direction.dtype != np.int8:
                return None
            if self.labels is not None and self._label_flat.dtype != np.uint8:
                return None
            self._c_direction = np.ascontiguousarray(self.direction)
            self._c_active = np.ascontiguousarray(self.active, dtype=np.uint8)
            self._c_lut = np.ascontiguousarray(self.grey_lut, dtype=np.float32)
            c = kernel.CAnisotropy()
            c.direction = self._c_direction.ctypes.data
            c.grid_labels = self._label_flat.ctypes.data if self.labels is not None else None
            c.dims[:] = [int(n) for n in self.direction.shape[:3]]
            c.active = self._c_active.ctypes.data
            c.lut = self._c_lut.ctypes.data
            c.n_labels, c.bins = int(self.active.size), _LUT_BINS
            self._c = c
        return self._c

    def apply(
        self,
        pixels: np.ndarray,
        labels: np.ndarray,
        plane: np.ndarray,
        engine: str | None = None,
        at: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """pixels (H, W) uint8 on the image plane `plane` (T_R<-image) with its nearest label
        image: the fibrous pixels darkened by their angle to the beam. Only those pixels are
        touched (gathered by index, so the cost follows their number). `engine`: 'fast' (the
        compiled kernel, for uint8 pixels and labels), 'reference' (numpy), None (fast where
        built); both give the same grey levels. `at`: (u, v) per pixel, where on the plane
        each pixel was sampled (husp.tissue.warp's map; the reference path reads the fibres
        there), None: the pixel's own place."""
        if kernel.check_engine(engine) == "fast" and pixels.dtype == np.uint8 == labels.dtype:
            c = self._kernel_setup()
            if c is not None and pixels.ndim == 2 and labels.shape == pixels.shape:
                return self._apply_fast(c, pixels, labels, plane, at)
        lab = _clip_labels(labels, self.active.size - 1)
        vs, us = np.nonzero(self.active[lab])
        if vs.size == 0:
            return pixels
        beam = plane[:3, 1] / np.linalg.norm(plane[:3, 1])
        a = (self.recording_to_fibre @ plane)[:3]
        # floor(x + 0.5): the rounding of scipy.ndimage order-0 sampling, so that on a fibre
        # grid equal to the label grid a pixel reads the very voxel its label came from
        pu, pv = (us, vs) if at is None else (at[0][vs, us], at[1][vs, us])
        ijk = np.floor(a[:, 0:1] * pu + a[:, 1:2] * pv + a[:, 3:4] + 0.5).astype(np.intp)
        nx, ny, nz = self.direction.shape[:3]
        inside = np.all((ijk >= 0) & (ijk < np.array([[nx], [ny], [nz]])), axis=0)
        # one gather on the flat arrays; outside the grid -> the extra zero row at the end
        flat = np.where(inside, (ijk[0] * ny + ijk[1]) * nz + ijk[2], nx * ny * nz)
        f = np.take(self._direction_rows, flat, axis=0).astype(np.float32)
        norm = np.sqrt(np.einsum("ij,ij->i", f, f))
        if self.labels is not None:
            lv = np.take(self._label_flat, flat)
        else:
            lv = lab[vs, us]
        ok = (norm > 0) & self.active[lv]  # one selection for every reason to skip
        vs, us, f, norm, lv = vs[ok], us[ok], f[ok], norm[ok], lv[ok]
        sin_t = np.minimum(np.abs(f @ beam.astype(np.float32)) / norm, 1.0)
        b = np.rint(sin_t * (_LUT_BINS - 1)).astype(np.intp)
        out = pixels.copy()
        val = pixels[vs, us] + self.grey_lut[lv, b]
        out[vs, us] = np.clip(np.rint(val), 0, 255).astype(pixels.dtype)
        return out

    def shader(self, plane: np.ndarray, engine=None, at=None):
        """apply(pixels, labels, plane, engine, at) for 8-bit images made band by band
        (husp.cases.plain_frame shades each band as soon as it is resliced, husp.tissue.warp
        as soon as it is warped, in their hand-offs): shade(pixels, labels, start, stop)
        darkens rows [start, stop) of `pixels` in place, the same grey levels as apply;
        None where apply's compiled kernel would not run (the reference engine, labels
        wider than 8 bits): use apply then."""
        c = self._kernel_setup() if kernel.check_engine(engine) == "fast" else None
        if c is None:
            return None
        c, kept = self._for_plane(c, plane)
        if at is None:
            rows, shape = kernel.anisotropy_rows(c), None
        else:
            mu, mv = (np.ascontiguousarray(m, dtype=np.float32) for m in at)
            rows, shape, kept = kernel.anisotropy_rows_at(c, mu, mv), mu.shape, (*kept, mu, mv)

        # _kept: the arrays the kernel's structure points into, alive with shade
        def shade(pixels: np.ndarray, labels: np.ndarray, start: int, stop: int,
                  _kept=kept) -> None:  # fmt: skip
            if not (pixels.dtype == labels.dtype == np.uint8 and pixels.shape == labels.shape
                    and shape in (None, pixels.shape)):  # fmt: skip
                raise ValueError("shade: 8-bit pixels and labels of one shape (the map's)")
            rows(pixels, labels, start, stop)

        return shade

    def shader_at(self, plane: np.ndarray, at: tuple[np.ndarray, np.ndarray], engine=None):
        """shader(plane, engine, at): the fibres read through the sampling map `at`."""
        return self.shader(plane, engine, at)

    def _for_plane(self, c, plane: np.ndarray):
        """The kernel's structure for this image's plane (a copy of `c` pointing at the
        plane's matrix and beam), and those arrays (to be kept alive while it is used)."""
        beam = (plane[:3, 1] / np.linalg.norm(plane[:3, 1])).astype(np.float32)
        to_fibre = np.ascontiguousarray((self.recording_to_fibre @ plane)[:3], np.float64)
        c = kernel.CAnisotropy.from_buffer_copy(c)  # per call: the plane is this image's
        c.image_to_fibre, c.beam = to_fibre.ctypes.data, beam.ctypes.data
        return c, (beam, to_fibre)

    def _apply_fast(self, c, pixels: np.ndarray, labels: np.ndarray, plane: np.ndarray, at=None):
        c, _kept = self._for_plane(c, plane)
        out = np.array(pixels, dtype=np.uint8, order="C")  # a copy, as the reference returns
        if at is None:
            kernel.anisotropy_apply(c, out, np.ascontiguousarray(labels))
        else:
            mu, mv = (np.ascontiguousarray(m, dtype=np.float32) for m in at)
            kernel.anisotropy_apply_at(c, out, np.ascontiguousarray(labels), mu, mv)
        return out
