"""Analytic shapes rasterised into a label volume: tubes along curved centrelines,
ellipsoids and depth layers. Coordinates are the phantom (= recording) frame in mm:
x across the limb, y along it (proximal -> distal), z depth below the skin (skin at z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator


@dataclass(frozen=True)
class Grid:
    """A regular voxel grid: voxel (i, j, k) has its centre at origin + spacing * (i, j, k)."""

    shape: tuple[int, int, int]
    spacing_mm: float
    origin_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def covering(cls, extent_mm: tuple[float, float, float], spacing_mm: float) -> Grid:
        shape = tuple(int(round(e / spacing_mm)) for e in extent_mm)
        half = spacing_mm / 2.0
        return cls(shape, spacing_mm, (half, half, half))

    def axis(self, n: int) -> np.ndarray:
        return self.origin_mm[n] + self.spacing_mm * np.arange(self.shape[n])

    def index_range(self, n: int, lo: float, hi: float) -> slice:
        """Voxel indices along axis n whose centres may fall in [lo, hi]."""
        a = int(np.floor((lo - self.origin_mm[n]) / self.spacing_mm))
        b = int(np.ceil((hi - self.origin_mm[n]) / self.spacing_mm)) + 1
        return slice(max(a, 0), min(max(b, 0), self.shape[n]))


def _interp(y: np.ndarray, v: np.ndarray):
    # PCHIP: smooth centrelines that never overshoot between control points
    return PchipInterpolator(y, v, extrapolate=True) if len(y) > 1 else (lambda q: v[0] + 0 * q)


@dataclass
class Tube:
    """A tube running along y with an elliptical cross-section.

    `path` rows are control points (y, x, z, a, b[, angle_deg]): centre (x, z), semi-axes a
    (across, before rotation) and b (in depth), the ellipse rotated by angle_deg in the x-z
    plane (positive turns +x towards -z, i.e. lifts the +a end). Ends are rounded over
    `cap_mm` so a bone or tendon ends smoothly."""

    path: list[tuple[float, ...]]
    cap_mm: float = 0.0

    def __post_init__(self):
        p = np.array([list(r) + [0.0] * (6 - len(r)) for r in self.path], dtype=float)
        self._p = p[np.argsort(p[:, 0])]
        y = self._p[:, 0]
        self.y0, self.y1 = float(y[0]), float(y[-1])
        self._f = [_interp(y, self._p[:, c]) for c in range(1, 6)]

    def at(self, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """(x, z, a, b, angle_rad) of the cross-section at y."""
        y = np.clip(np.asarray(y, dtype=float), self.y0, self.y1)
        x, z, a, b, ang = (f(y) for f in self._f)
        return x, z, a, b, np.radians(ang)

    def tangent(self, y: np.ndarray) -> np.ndarray:
        """Unit centreline tangent (dx/dy, 1, dz/dy) normalised, (len(y), 3): the fibre axis
        of a tendon, nerve or muscle built on this tube."""
        y = np.clip(np.asarray(y, dtype=float), self.y0, self.y1)
        d = [f.derivative()(y) if hasattr(f, "derivative") else 0.0 * y for f in self._f[:2]]
        t = np.stack([d[0], np.ones_like(y), d[1]], axis=-1)
        return t / np.linalg.norm(t, axis=-1, keepdims=True)

    def bounds(self) -> tuple[tuple[float, float], ...]:
        y = np.linspace(self.y0, self.y1, 200)
        x, z, a, b, _ = self.at(y)
        r = np.maximum(a, b)
        return ((x - r).min(), (x + r).max()), (self.y0, self.y1), ((z - r).min(), (z + r).max())

    def local(self, grid: Grid, box: tuple[slice, slice, slice]):
        """Cross-section coordinates over a sub-box: (u, v) in mm along the rotated ellipse
        axes and the normalised radius rho (< 1 inside)."""
        xs, ys, zs = (grid.axis(n)[box[n]] for n in range(3))
        cx, cz, a, b, ang = self.at(ys)
        scale = np.ones_like(ys)
        if self.cap_mm > 0:  # rounded ends: shrink the section as the end approaches
            d = np.minimum(ys - self.y0, self.y1 - ys)
            scale = np.sqrt(np.clip(1.0 - ((self.cap_mm - d) / self.cap_mm).clip(0) ** 2, 0, 1))
        dx = xs[:, None, None] - cx[None, :, None]
        dz = zs[None, None, :] - cz[None, :, None]
        c, s = np.cos(ang)[None, :, None], np.sin(ang)[None, :, None]
        u = dx * c - dz * s
        v = dx * s + dz * c
        aa = (a * scale)[None, :, None] + 1e-9
        bb = (b * scale)[None, :, None] + 1e-9
        inside_y = ((ys >= self.y0) & (ys <= self.y1))[None, :, None]
        rho = np.sqrt((u / aa) ** 2 + (v / bb) ** 2)
        rho = np.where(inside_y, rho, np.inf)
        return u, v, rho


@dataclass
class Ellipsoid:
    """An ellipsoid: centre (x, y, z), semi-axes (ax, ay, az), rotated by angle_deg about y."""

    centre: tuple[float, float, float]
    semi: tuple[float, float, float]
    angle_deg: float = 0.0

    def bounds(self):
        r = max(self.semi)
        return tuple((c - r, c + r) for c in self.centre)

    def local(self, grid: Grid, box):
        u, _dy, v, rho = self._axes(grid, box)
        return u, v, rho

    def _axes(self, grid: Grid, box):
        """Coordinates along its own axes (x turned by angle_deg, y, depth) and rho."""
        xs, ys, zs = (grid.axis(n)[box[n]] for n in range(3))
        dx = xs[:, None, None] - self.centre[0]
        dy = ys[None, :, None] - self.centre[1]
        dz = zs[None, None, :] - self.centre[2]
        ang = np.radians(self.angle_deg)
        u = dx * np.cos(ang) - dz * np.sin(ang)
        v = dx * np.sin(ang) + dz * np.cos(ang)
        ax, ay, az = self.semi
        rho = np.sqrt((u / ax) ** 2 + (dy / ay) ** 2 + (v / az) ** 2)
        return u, dy, v, rho


@dataclass
class Layer:
    """A layer parallel to the skin between depths top_mm and bottom_mm (constants, or
    control points (y, depth) interpolated along the limb), with a gentle seeded undulation
    of `wave_mm` so the interfaces are not ruler-straight."""

    top_mm: float | list[tuple[float, float]]
    bottom_mm: float | list[tuple[float, float]]
    wave_mm: float = 0.0

    def _depth(self, spec, ys):
        if isinstance(spec, (int, float)):
            return np.full_like(ys, float(spec))
        p = np.array(spec, dtype=float)
        return np.interp(ys, p[:, 0], p[:, 1])

    def bounds(self):
        deep = (
            self.bottom_mm
            if isinstance(self.bottom_mm, (int, float))
            else max(d for _, d in self.bottom_mm)
        )
        top = (
            self.top_mm if isinstance(self.top_mm, (int, float)) else min(d for _, d in self.top_mm)
        )
        w = 1.6 * self.wave_mm
        return (-1e9, 1e9), (-1e9, 1e9), (max(top - w, 0.0), deep + w)

    def local(self, grid: Grid, box):
        xs, ys, zs = (grid.axis(n)[box[n]] for n in range(3))
        top = self._depth(self.top_mm, ys)[None, :, None]
        bot = self._depth(self.bottom_mm, ys)[None, :, None]
        wave = self.wave_mm * (
            np.sin(xs[:, None, None] * 0.31 + ys[None, :, None] * 0.07)
            + 0.5 * np.sin(xs[:, None, None] * 0.11 - ys[None, :, None] * 0.19 + 1.3)
        )
        zz = zs[None, None, :]
        mid, half = (top + bot) / 2, (bot - top) / 2
        rho = np.abs(zz - (mid + wave * (bot > top))) / np.maximum(half, 1e-6)
        u = np.broadcast_to(xs[:, None, None], rho.shape)
        v = zz - top
        return u, v, rho


def box_of(grid: Grid, prim) -> tuple[slice, slice, slice] | None:
    b = prim.bounds()
    box = tuple(grid.index_range(n, b[n][0], b[n][1]) for n in range(3))
    if any(s.stop <= s.start for s in box):
        return None
    return box


@dataclass
class Band(Ellipsoid):
    """A flat band whose fibres run ACROSS the limb (along x): an ellipsoid with semi-axes
    (ax along the fibres, ay, az), tilted by angle_deg about y (positive lifts the +x end);
    its texture coordinates (u, v) are its own cross-section (along y, in depth), so a
    tendon's fibrils run along x -- the subscapularis on a transverse probe, the ATFL."""

    def local(self, grid: Grid, box):
        _along, dy, depth, rho = self._axes(grid, box)
        return np.broadcast_to(dy, rho.shape), depth, rho
