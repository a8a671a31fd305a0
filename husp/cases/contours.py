"""Outlines of structures in an image: trace a label image (from a resliced label volume)
with contourpy's marching squares (matplotlib's contour engine) at level 0.5 of each
structure's mask. The mask is padded by one pixel so outlines that reach the image border
close along it. Polylines are (K, 2) arrays of image pixel coordinates (column, row)."""

from __future__ import annotations

from dataclasses import dataclass

import contourpy
import numpy as np
from scipy import ndimage

from husp.cases.format import Structure


@dataclass
class Contour:
    structure: str
    kind: str
    colour: str
    polylines: list[np.ndarray]  # each (K, 2): (column, row) in image pixels


def trace_mask(
    mask: np.ndarray, min_points: int = 3, offset=(0, 0), shape=None
) -> list[np.ndarray]:
    """Closed outlines of a boolean (H, W) mask, in (column, row) pixel coordinates. `mask`
    may be a crop at `offset` (row, column) of an image of `shape`."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return []
    cols = np.flatnonzero(mask.any(axis=0))
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    # trace only the structure's bounding box (padded by one pixel so outlines close)
    padded = np.pad(mask[r0:r1, c0:c1].astype(np.float32), 1)
    gen = contourpy.contour_generator(z=padded, line_type=contourpy.LineType.Separate)
    h, w = shape if shape is not None else mask.shape
    shift = (c0 + offset[1] - 1.0, r0 + offset[0] - 1.0)
    out = []
    for line in gen.lines(0.5):
        if len(line) >= min_points:
            pts = np.asarray(line, dtype=np.float64) + shift
            pts[:, 0] = np.clip(pts[:, 0], 0, w - 1)
            pts[:, 1] = np.clip(pts[:, 1], 0, h - 1)
            out.append(pts)
    return out


def trace_labels(labels: np.ndarray, structures: list[Structure]) -> list[Contour]:
    """One Contour per labelled structure present in the (H, W) label image."""
    if labels.size == 0:
        return []
    lab = labels if np.issubdtype(labels.dtype, np.integer) else labels.astype(np.int64)
    boxes = ndimage.find_objects(np.clip(lab, 0, None))  # one pass: every label's box
    out = []
    for s in structures:
        if s.label is None or s.label > len(boxes) or boxes[s.label - 1] is None:
            continue
        box = boxes[s.label - 1]
        lines = trace_mask(lab[box] == s.label, offset=(box[0].start, box[1].start),
                           shape=lab.shape)  # fmt: skip
        if lines:
            out.append(Contour(s.name, s.kind, s.colour, lines))
    return out
