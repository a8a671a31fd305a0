"""The tissue stage of a reslice frame: where each image pixel samples the plane, given the
probe's force and the heartbeat (docs/tissue.md §2-§3).

    stage = TissueDeformation(case)
    m = stage.sampling_map(engine, plane, scan)   # SamplingMap, or None: nothing moves

The compression (husp.tissue.compression) gives every column its source rows; the
pulsation (husp.tissue.pulsation) moves the tissue radially about each artery in view;
the two compose into one map (u, v) per pixel that husp.tissue.warp applies to the echo
volume and to the label volume alike, so the outlines and the target check follow the
deformed image. A map is only made when something moves (pressure > 0, or an artery in
view away from end-diastole): at rest the engine's plain reslice is used, unchanged.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from husp.cases import kernel
from husp.cases.reslice import reslice
from husp.tissue import compression, pulsation
from husp.tissue.frames import WarpedFrames
from husp.tissue.warp import warped_reslice


@dataclass(frozen=True)
class SamplingMap:
    u: np.ndarray  # (H, W) float32: the plane's column each pixel shows
    v: np.ndarray  # (H, W) float32: the plane's row (depth) each pixel shows
    pulsing: bool  # an artery in view is moved by the heartbeat
    # nothing moves (no force, no artery in view beats): the map is the identity, and the
    # engine shows the plain frame (husp.cases.plain_frame) instead of warping through it
    at_rest: bool = False

    def __post_init__(self) -> None:
        # read-only: the engine's last frame keeps them without a copy (husp.tissue.frames)
        self.u.flags.writeable = False
        self.v.flags.writeable = False


class TissueDeformation:
    """The compression model and the arteries of one case."""

    def __init__(self, case) -> None:
        self.model = compression.CompressionModel(case.structures)
        self.artery_labels = np.array(
            [s.label for s in case.structures if s.kind == "artery" and s.label], dtype=np.int64
        )
        self.width_mm = case.probe.width_mm
        # the last plane's label image and compression: a still probe at one pressure, only
        # the heartbeat advancing, recomputes the pulsation alone (docs/tissue.md §6)
        self._still: _Still | None = None
        self._lock = threading.Lock()
        self.frames = WarpedFrames()

    def arteries_visible(self, labels: np.ndarray) -> bool:
        """Whether an artery shows in this label image (then the image beats)."""
        # each label as a Python int: compared in the image's own type (np.isin, with the
        # int64 labels, casts the whole image to int64 for each: 5x the time)
        return any(bool((labels == int(v)).any()) for v in self.artery_labels)

    def sampling_map(self, engine, plane: np.ndarray, scan) -> SamplingMap | None:
        """The map of the image `engine.render` makes on `plane` under `scan` (a
        husp.scanner.state.ScanState), or None when the tissue is at rest."""
        stress = compression.stress_kpa(scan.pressure_n, self.width_mm)
        a = pulsation.widening(scan.t_s) if self.artery_labels.size else 0.0
        if stress <= 0.0 and a <= 0.0:
            return None
        h, w = engine.height_px, engine.width_px
        still = self._compressed(engine, plane, stress, h, w)
        arteries = still.arteries
        if still.fast:
            return self._sampling_map_fast(still.src_v, arteries, h, w, a)
        rows = np.arange(h, dtype=np.float32)[:, None]
        cols = np.arange(w, dtype=np.float32)[None, :]
        if stress > 0.0:
            src_v = still.src_v.copy()  # the map's own: the kept one stays as computed
        else:
            src_v = np.broadcast_to(rows, (h, w)).astype(np.float32)
        u = np.broadcast_to(cols, (h, w)).astype(np.float32)
        moved = pulsation.displacement(_shown(arteries, src_v), a, h, w)
        if moved is None:
            return SamplingMap(u, src_v, pulsing=bool(arteries), at_rest=stress <= 0.0)
        du, dv, box = moved
        # the tissue at p came from p - its displacement; composed with the compression
        # inside the box only (outside, nothing moved)
        pu = u - du
        pv = rows - dv
        v = src_v.copy()
        if stress > 0.0:
            v[box] = ndimage.map_coordinates(src_v, [pv[box], pu[box]], order=1, mode="nearest")
        else:
            v[box] = pv[box]
        return SamplingMap(pu, v, pulsing=True)

    def _compressed(self, engine, plane: np.ndarray, stress: float, h: int, w: int) -> _Still:
        """The plane's label image, its compression's source rows (None at no pressure) and
        its arteries: the last call's when the plane, the pressure and the engine are the
        same, so that only the pulsation is computed again."""
        with self._lock:
            last = self._still
        if (
            last is not None
            and last.stress == stress
            and last.kernels == engine.kernels
            and last.shape == (h, w)
            and np.array_equal(last.plane, plane)
        ):
            return last
        mm = engine.case.probe.mm_per_px
        volume = engine.case.labels
        if stress > 0.0 and engine.kernels == "fast" and _grid_supported(volume):
            # the compiled map reads the deep label image at its solved columns and the
            # arteries at every second row and column alone: only those are resliced (the
            # same nearest samples, bit for bit: the warp's sum is the reslice's)
            ext = h + compression.extra_rows(h)
            outside = _outside_value(self.model.outside, volume.data.dtype)
            step = 2  # arteries_in's
            cols = compression.solved_columns(w, mm)
            # the solved columns (deep_column_labels) and the arteries' grid in one warp
            column_labels, even = _grids_labels(volume, plane, (
                (cols, np.arange(ext)), (np.arange(0, w, step), np.arange(0, ext, step))),
                outside)  # fmt: skip
            src_v = compression.source_rows_of_columns(self.model, column_labels, w, h, stress, mm)
            src_v.flags.writeable = False  # kept for the next frames: never changed
            arteries = pulsation.arteries_on_grid(even, self.artery_labels, step)
            still = _Still(plane.copy(), stress, engine.kernels, (h, w), True, src_v, arteries)
            with self._lock:
                self._still = still
            return still
        if stress <= 0.0 and engine.kernels == "fast" and _grid_supported(volume):
            # no pressure: only the arteries are wanted, counted on every second row and
            # column -- those samples alone are resliced (the same nearest samples, bit for
            # bit), not the whole label image (the warp makes the frame's own labels)
            step = 2  # arteries_in's
            even = _grid_labels(volume, plane, np.arange(0, w, step), np.arange(0, h, step), 0)
            arteries = pulsation.arteries_on_grid(even, self.artery_labels, step)
            still = _Still(plane.copy(), stress, engine.kernels, (h, w), True, None, arteries)
            with self._lock:
                self._still = still
            return still
        if stress > 0.0:
            # deeper than the image, and marked where the volume ends (no tissue to squeeze)
            ext = h + compression.extra_rows(h)
            outside = _outside_value(self.model.outside, volume.data.dtype)
            lab = reslice(volume, plane, w, ext, 0, outside, engine.kernels)
        else:
            lab = engine.label_image(plane, w, h)
        fast = engine.kernels == "fast" and kernel.compression_supports(lab)
        src_v = None
        if stress > 0.0:
            src_v = compression.source_rows(
                self.model, lab, h, stress, mm, "fast" if fast else "reference"
            )
            src_v.flags.writeable = False  # kept for the next frames: never changed
        arteries = pulsation.arteries_in(lab, self.artery_labels)
        still = _Still(plane.copy(), stress, engine.kernels, (h, w), fast, src_v, arteries)
        with self._lock:
            self._still = still
        return still

    def deep_labels(self, engine, plane: np.ndarray) -> np.ndarray:
        """The plane's label image extra_rows deeper than the image, (h + extra, w), its
        samples outside the volume marked with the model's `outside` label (clipped to the
        volume's type): what the compression squeezes up into the image."""
        h, w = engine.height_px, engine.width_px
        volume = engine.case.labels
        ext = h + compression.extra_rows(h)
        outside = _outside_value(self.model.outside, volume.data.dtype)
        return reslice(volume, plane, w, ext, 0, outside, engine.kernels)

    def deep_column_labels(self, engine, plane: np.ndarray) -> np.ndarray:
        """deep_labels at the solved columns alone, (h + extra, len(compression.
        solved_columns)): exactly the samples the compiled map solves its springs on (the
        page's copy of the map is solved from them, husp.tissue.page_warp)."""
        h, w = engine.height_px, engine.width_px
        volume = engine.case.labels
        cols = compression.solved_columns(w, engine.case.probe.mm_per_px)
        if engine.kernels == "fast" and _grid_supported(volume):
            ext = h + compression.extra_rows(h)
            outside = _outside_value(self.model.outside, volume.data.dtype)
            return _grid_labels(volume, plane, cols, np.arange(ext), outside)
        return np.ascontiguousarray(self.deep_labels(engine, plane)[:, cols])

    def source_rows(self, engine, plane: np.ndarray, stress: float) -> np.ndarray | None:
        """The compression's source rows of the image on `plane` at `stress` kPa, (h, w)
        float32 read-only (the map's v before the heartbeat), or None at no stress: the
        same array sampling_map composes its map from."""
        if stress <= 0.0:
            return None
        return self._compressed(engine, plane, stress, engine.height_px, engine.width_px).src_v

    def arteries_shown(self, engine, plane: np.ndarray, stress: float) -> list:
        """The arteries in view of the image on `plane` at `stress` kPa, where the
        (compressed) image shows them: the circles the heartbeat widens in sampling_map."""
        still = self._compressed(engine, plane, stress, engine.height_px, engine.width_px)
        return _shown(still.arteries, still.src_v) if still.src_v is not None else still.arteries

    def _sampling_map_fast(self, src_v, arteries, h: int, w: int, a: float):
        """sampling_map's answer from the compiled kernels (husp_sampling.c): the same map
        to float rounding (tests/test_tissue_sampling_kernel.py)."""
        rows = np.arange(h, dtype=np.float32)
        shown = _shown(arteries, src_v) if src_v is not None else arteries
        if a > 0.0 and shown:
            circles = [(art.column, art.row, art.radius_px) for art in shown]
            u, v = kernel.pulsation_map(circles, a, pulsation.TAPER_RADII, src_v, h, w)
            return SamplingMap(u, v, pulsing=True)
        u = np.broadcast_to(np.arange(w, dtype=np.float32)[None, :], (h, w)).copy()
        at_rest = src_v is None
        if src_v is None:
            src_v = np.broadcast_to(rows[:, None], (h, w))
        # the map's own copy
        return SamplingMap(u, src_v.copy(), pulsing=bool(arteries), at_rest=at_rest)


@dataclass(frozen=True)
class _Still:
    """What a plane at one pressure gives every frame until the probe or the force moves."""

    plane: np.ndarray
    stress: float
    kernels: str
    shape: tuple[int, int]
    fast: bool  # the compiled kernels made it
    src_v: np.ndarray | None  # the compression's source rows (read-only); None: no pressure
    arteries: list


def _grid_supported(volume) -> bool:
    """Label volumes the compiled map reslices on a grid of its own (_grid_labels)."""
    return kernel.reslice_supports(volume.data) and kernel.compression_supports(volume.data)


@functools.lru_cache(maxsize=8)
def _grid(cols: bytes, rows: bytes) -> tuple[np.ndarray, np.ndarray]:
    """The plane points (u, v) of the image grid's columns x rows (int64 arrays' bytes) as
    read-only float32 arrays, (rows, columns) each: the same for every frame of one size."""
    c, r = np.frombuffer(cols, np.int64), np.frombuffer(rows, np.int64)
    u = np.broadcast_to(c.astype(np.float32)[None, :], (r.size, c.size)).copy()
    v = np.broadcast_to(r.astype(np.float32)[:, None], u.shape).copy()
    u.flags.writeable = v.flags.writeable = False
    return u, v


def _grid_labels(volume, plane: np.ndarray, cols, rows, fill: int) -> np.ndarray:
    """The plain label image's samples at image columns `cols` x rows `rows`: the reslice's
    nearest samples there, exactly (the warp kernel takes the same index sum)."""
    key = (np.asarray(cols, np.int64).tobytes(), np.asarray(rows, np.int64).tobytes())
    u, v = _grid(*key)
    return warped_reslice(volume, plane, u, v, order=0, fill=fill, engine="fast")


# the joined grids' points are laid out in rows of this many (the warp's bands are rows)
_JOINED_ROW = 1024


@functools.lru_cache(maxsize=8)
def _joined_grid(key: tuple) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The points of several grids ((cols bytes, rows bytes) each) one after the other in
    one map of _JOINED_ROW-wide rows, the last padded with NaN (the warp's fill), and each
    grid's (start, shape) in it."""
    us, vs, places, start = [], [], [], 0
    for cols, rows in key:
        u, v = _grid(cols, rows)
        us.append(u.ravel())
        vs.append(v.ravel())
        places.append((start, u.shape))
        start += u.size
    pad = -start % _JOINED_ROW
    u = np.concatenate([*us, np.full(pad, np.nan, np.float32)]).reshape(-1, _JOINED_ROW)
    v = np.concatenate([*vs, np.full(pad, np.nan, np.float32)]).reshape(-1, _JOINED_ROW)
    u.flags.writeable = v.flags.writeable = False
    return u, v, tuple(places)


def _grids_labels(volume, plane: np.ndarray, grids, fill: int) -> list[np.ndarray]:
    """_grid_labels of each (cols, rows) of `grids`, taken in one warp (one hand-off to the
    band pool instead of one a grid): the same samples, each point's sum being its own."""
    key = tuple((np.asarray(c, np.int64).tobytes(), np.asarray(r, np.int64).tobytes())
                for c, r in grids)  # fmt: skip
    u, v, places = _joined_grid(key)
    flat = warped_reslice(volume, plane, u, v, order=0, fill=fill, engine="fast").ravel()
    return [flat[a : a + shape[0] * shape[1]].reshape(shape) for a, shape in places]


def _outside_value(value: int, dtype) -> int:
    """The fill that marks 'outside the volume' in a label image of `dtype` (the label
    after every structure's, or the type's top when that does not fit)."""
    return int(min(value, np.iinfo(dtype).max))


def _shown(arteries: list, src_v: np.ndarray) -> list:
    """The arteries (found in the uncompressed plane) where the compressed image shows
    them: the row whose source is their centre's row, in their centre's column."""
    out = []
    h, w = src_v.shape
    for art in arteries:
        c = int(np.clip(round(art.column), 0, w - 1))
        col = src_v[:, c]
        if art.row > col[-1]:
            continue  # pushed below the image
        row = float(np.interp(art.row, col, np.arange(h, dtype=np.float32)))
        out.append(pulsation.Artery(art.column, row, art.radius_px))
    return out
