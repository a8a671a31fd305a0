"""The image's geometry from the console's depth and zoom (docs/image-engine.md §2d).

The display keeps the case's pixel box (probe.width_px x probe.height_px): the field of
view -- the probe's width by the console's depth, divided by the zoom about its centre --
is fitted into it at square pixels. At the console's defaults that is the case's own image
(probe.mm_per_px, the same pixels as before the console existed); a deeper image has
coarser pixels and fewer columns (the box's height is the limit), a shallower one keeps
the pixel size and has fewer rows, and a zoom of 2 shows half the width and depth at half
the pixel size: the same pixel count, finer mm/px.

The pressed and pulsing tissue's sampling map (husp.tissue.deform) is made once a frame on
the case's base image; `View.points_of` carries it onto a view's pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from husp.cases import kernel
from husp.cases.format import ProbeGeometry
from husp.scanner.state import ConsoleSettings


@dataclass(frozen=True)
class View:
    width_px: int
    height_px: int
    mm_per_px: float
    left_mm: float  # lateral position of column 0 from the full image's left edge
    top_mm: float  # depth of row 0 below the skin
    depth_mm: float  # the console's depth: the full image's height (the TGC bands span it)

    @property
    def width_mm(self) -> float:
        return (self.width_px - 1) * self.mm_per_px

    @property
    def height_mm(self) -> float:
        return (self.height_px - 1) * self.mm_per_px

    def row_depths_mm(self) -> np.ndarray:
        """The depth below the skin of each row."""
        return self.top_mm + self.mm_per_px * np.arange(self.height_px)

    def to_base_pixels(self, probe: ProbeGeometry) -> np.ndarray:
        """4x4: this view's pixel (u, v, 0, 1) -> the case's base image pixel (the image
        ImageEngine.plane maps), so plane(pose) @ this is the view's image-to-recording."""
        k = self.mm_per_px / probe.mm_per_px
        m = np.eye(4)
        m[0, 0] = m[1, 1] = k
        m[0, 3] = self.left_mm / probe.mm_per_px
        m[1, 3] = self.top_mm / probe.mm_per_px
        return m

    def points_of(
        self,
        probe: ProbeGeometry,
        map_u: np.ndarray,
        map_v: np.ndarray,
        rows_mm: np.ndarray | None = None,
        engine: str | None = "reference",
    ) -> tuple[np.ndarray, np.ndarray]:
        """Where each pixel of this view shows the plane, in this view's pixels ((u, v),
        (H, W) float32 each), given the sampling map of the case's base image (map_u, map_v:
        the base image's column and row each base pixel shows, husp.tissue.deform). The
        map's displacement is interpolated between base pixels (bilinear); below the base
        image (a deeper view) its deepest row's displacement goes on. `rows_mm`: the depths
        of the rows wanted (default: this view's rows). The numpy code is the reference;
        `engine` "fast" runs the same sums in one compiled pass over bands of rows
        (firmware/render/husp_view_points.c; None: the default engine, husp.cases.kernel)."""
        m0, s = probe.mm_per_px, self.mm_per_px
        h0, w0 = map_u.shape
        if (
            rows_mm is None
            and (self.height_px, self.width_px) == (h0, w0)
            and s == m0
            and self.left_mm == self.top_mm == 0.0
        ):
            return (np.asarray(map_u, dtype=np.float32), np.asarray(map_v, dtype=np.float32))
        z = self.row_depths_mm() if rows_mm is None else np.asarray(rows_mm, dtype=np.float64)
        bu = (self.left_mm + s * np.arange(self.width_px)) / m0  # base pixels
        bv = z / m0
        if kernel.check_engine(engine) == "fast":
            return kernel.view_points(map_u, map_v, bv, bu, m0, s, self.left_mm, self.top_mm)
        du = np.asarray(map_u, dtype=np.float64) - np.arange(w0)[None, :]
        dv = np.asarray(map_v, dtype=np.float64) - np.arange(h0)[:, None]
        su = bu[None, :] + bilinear_on_grid(du, bv, bu)
        sv = bv[:, None] + bilinear_on_grid(dv, bv, bu)
        u = (su * m0 - self.left_mm) / s
        v = (sv * m0 - self.top_mm) / s
        return u.astype(np.float32), v.astype(np.float32)


def _lerp_indices(x: np.ndarray, n: int):
    """The two neighbours and the weight of the second for each fractional index `x` on an
    axis of n samples, clamped to [0, n - 1] (the edge sample goes on beyond it)."""
    x = np.clip(x, 0.0, n - 1.0)
    i0 = np.minimum(np.floor(x).astype(np.intp), max(n - 2, 0))
    i1 = np.minimum(i0 + 1, n - 1)
    return i0, i1, x - i0


def bilinear_on_grid(image: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """(len(rows), len(cols)): `image` interpolated bilinearly at every (row, col) of the
    grid of fractional indices (scipy.ndimage.map_coordinates, order 1, mode "nearest",
    on that grid: the same values to float rounding). The grid is a product, so the
    interpolation is two 1-D passes: along the columns for the rows wanted, then along the
    rows -- a few passes over the image instead of map_coordinates' general 2-D sampling
    (20 ms a zoomed frame's two maps, issue 16)."""
    r0, r1, tr = _lerp_indices(np.asarray(rows, dtype=np.float64), image.shape[0])
    c0, c1, tc = _lerp_indices(np.asarray(cols, dtype=np.float64), image.shape[1])
    tr = tr[:, None]
    across = image[r0] * (1.0 - tr) + image[r1] * tr
    return across[:, c0] * (1.0 - tc) + across[:, c1] * tc


def view_of(probe: ProbeGeometry, console: ConsoleSettings) -> View:
    """The view the console asks for on a case's probe."""
    # the base image's width and height, exactly (the probe's mm rounded to whole pixels)
    full_w = (probe.width_px - 1) * probe.mm_per_px
    full_d = (probe.height_px - 1) * probe.mm_per_px
    depth = float(console.depth_mm) if console.depth_mm is not None else full_d
    fov_w, fov_d = full_w / console.zoom, depth / console.zoom
    k = max(fov_w / full_w, fov_d / full_d)
    s = probe.mm_per_px * k
    w = int(round(fov_w / s)) + 1
    h = int(round(fov_d / s)) + 1
    if console.zoom_centre_mm is not None:
        cx, cz = console.zoom_centre_mm
    else:
        cx, cz = full_w / 2.0, depth / 2.0
    left = float(np.clip(cx - fov_w / 2.0, 0.0, full_w - fov_w))
    top = float(np.clip(cz - fov_d / 2.0, 0.0, depth - fov_d))
    return View(w, h, s, left, top, depth)
