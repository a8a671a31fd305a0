"""Nearest tagged frame for a probe pose (the original system's method), fast at 100k frames.

Pose distance between poses (p1, R1) and (p2, R2), p = contact point (mm), R = R_P<-b:

    d = sqrt(|p1 - p2|² + (w · θ)²),   θ = angle of R1ᵀ·R2 in degrees,

with w (`deg_weight_mm`, default 0.5 mm per degree) saying how many millimetres one degree
of orientation difference is worth.

Index: a scipy cKDTree over the embedding e = [p, c·vec(R)], c = w·(180/π)/√2. Since
‖R1 − R2‖_F = 2√2·sin(θ/2) ≤ √2·θ, the embedding distance never exceeds d, so a k-nearest
query in the embedding followed by exact re-ranking is exact once the k-th embedding
distance is at least the best exact distance found (k doubles until then).

Two searches give the same frame (docs/image-engine.md §2b): `index="grid"`, the compiled
kernel of firmware/render/husp_nearest.c over frames bucketed in square cells of the pad's
(x, y) (rings of cells outwards until the ring is farther than the best frame), and
`index="kdtree"`, the cKDTree search above. The default takes the grid where the kernel is
built and the frames are spread over the pad (no cell holds more than MAX_CELL_FRAMES), else
the tree.

Hysteresis: `FrameIndex.select` keeps the frame it showed last unless another frame is
nearer by more than `hysteresis_mm` (in units of d), so the image does not flicker between
two nearly equidistant frames.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from husp.cases import kernel
from husp.rotations import rotation_angle_deg

FRAMES_PER_CELL = 8  # the grid's cell size: about this many frames a cell, spread evenly
MAX_CELL_FRAMES = 4096  # frames heaped in one spot (a fan sweep): the tree searches better


def pose_distance(p1, r1, p2, r2, deg_weight_mm: float = 0.5) -> np.ndarray:
    dp = np.linalg.norm(np.asarray(p1) - np.asarray(p2), axis=-1)
    return np.hypot(dp, deg_weight_mm * rotation_angle_deg(r1, r2))


class FrameIndex:
    def __init__(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        deg_weight_mm: float = 0.5,
        hysteresis_mm: float = 0.5,
        index: str | None = None,
    ):
        self.positions = np.asarray(positions, dtype=np.float64)
        self.rotations = np.asarray(rotations, dtype=np.float64)
        n = self.positions.shape[0]
        if n == 0 or self.positions.shape != (n, 3) or self.rotations.shape != (n, 3, 3):
            raise ValueError("positions (N,3) and rotations (N,3,3) with N >= 1")
        if deg_weight_mm < 0 or hysteresis_mm < 0:
            raise ValueError("weights must be >= 0")
        self.deg_weight_mm = float(deg_weight_mm)
        self.hysteresis_mm = float(hysteresis_mm)
        self._c = self.deg_weight_mm * (180.0 / np.pi) / np.sqrt(2.0)
        if index not in (None, "grid", "kdtree"):
            raise ValueError(f"unknown frame index {index!r} (grid, kdtree)")
        if not np.isfinite(self.positions).all() or not np.isfinite(self.rotations).all():
            raise ValueError("frame poses must be finite")
        self._grid = None
        if index != "kdtree" and kernel.available():
            self._grid = self._build_grid()
        if index == "grid" and self._grid is None:
            kernel.load_library()  # KernelLibraryError names the missing library
            raise ValueError(f"frames heaped in one spot: more than {MAX_CELL_FRAMES} in a cell")
        self.kind = "grid" if self._grid is not None else "kdtree"
        self._tree = None
        if self._grid is None:
            self._tree = cKDTree(self._embed(self.positions, self.rotations))
        self.current: int | None = None

    def _build_grid(self) -> kernel.CFrameGrid | None:
        """Frames sorted by cell for the compiled search; None if they heap in one spot."""
        n = len(self)
        xy = self.positions[:, :2]
        lo, span = xy.min(axis=0), np.ptp(xy, axis=0)
        area = float(max(span[0], 1e-3) * max(span[1], 1e-3))
        cell = max(np.sqrt(area * FRAMES_PER_CELL / n), 1e-3)
        nx, ny = (np.floor(span / cell).astype(np.int64) + 1).tolist()
        ij = np.floor((xy - lo) / cell).astype(np.int64)
        ij = np.minimum(ij, [nx - 1, ny - 1])
        key = ij[:, 0] * ny + ij[:, 1]
        counts = np.bincount(key, minlength=nx * ny)
        if counts.max() > MAX_CELL_FRAMES:
            return None
        self._order = np.argsort(key, kind="stable")
        self._grid_pos = np.ascontiguousarray(self.positions[self._order])
        self._grid_rot = np.ascontiguousarray(self.rotations[self._order].reshape(n, 9))
        self._cell_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        g = kernel.CFrameGrid()
        g.position, g.rotation = self._grid_pos.ctypes.data, self._grid_rot.ctypes.data
        g.cell_start = self._cell_start.ctypes.data
        g.nx, g.ny, g.x0, g.y0, g.cell = nx, ny, float(lo[0]), float(lo[1]), float(cell)
        g.deg_weight_mm = self.deg_weight_mm
        return g

    def __len__(self) -> int:
        return self.positions.shape[0]

    def _embed(self, p, r):
        p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        r = np.asarray(r, dtype=np.float64).reshape(-1, 9)
        return np.hstack([p, self._c * r])

    def distance(self, position, rotation, index) -> np.ndarray:
        idx = np.asarray(index)
        return pose_distance(
            self.positions[idx], self.rotations[idx], position, rotation, self.deg_weight_mm
        )

    def nearest(self, position, rotation) -> tuple[int, float]:
        """The exactly nearest frame under the pose distance: (index, distance)."""
        if self._grid is not None:
            i, d = kernel.nearest_frame(self._grid, position, rotation)
            if i < 0:
                raise ValueError("the query pose must be finite")
            return int(self._order[i]), d
        q = self._embed(position, rotation)[0]
        n = len(self)
        k = min(8, n)
        while True:
            emb_d, idx = self._tree.query(q, k=k)
            emb_d, idx = np.atleast_1d(emb_d), np.atleast_1d(idx)
            d = self.distance(position, rotation, idx)
            best = int(np.argmin(d))
            if k >= n or emb_d[-1] >= d[best]:
                return int(idx[best]), float(d[best])
            k = min(n, 4 * k)

    def select(self, position, rotation) -> tuple[int, float]:
        """Nearest frame with hysteresis (stateful): (index, distance)."""
        i, d = self.nearest(position, rotation)
        if self.current is not None and self.current != i:
            d_cur = float(self.distance(position, rotation, self.current))
            if d_cur <= d + self.hysteresis_mm:
                return self.current, d_cur
        self.current = i
        return i, d

    def reset(self) -> None:
        self.current = None
