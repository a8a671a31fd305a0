"""Crop an imported recording to its image: a scanner's frames carry black (or constant)
borders around the B-mode picture, and a black band above the skin; left in, the depth
scale would start above the skin and the image would look narrower than the probe.

`content_box(case)` finds the box outside which every frame is black or constant (the same
in every frame: a border, a logo, a frozen caption); `crop_case(case, box)` keeps that box
and moves each frame's pixel-to-recording matrix by the box's corner, so every kept pixel
stays where it was in the recording frame (the poses a frame stands for follow: its
contact point is now the top of the box, the skin). Boxes are half-open pixel ranges
(x0, y0, x1, y1): columns x0 … x1 − 1, rows y0 … y1 − 1, of the case's stored frames.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from husp.cases.errors import CaseError
from husp.cases.format import Case, Frames

#: a pixel whose grey level spans at most this over the frames is constant (a border)
CONSTANT_GREY = 8
#: a row or column is part of the image when at least this share of its pixels is
CONTENT_SHARE = 0.2
MIN_BOX_PX = 8


def _frames(case: Case) -> Frames:
    if case.frames is None or case.frames.count == 0:
        raise CaseError(case.id, "image_source.frames", "cropping needs tagged frames")
    return case.frames


def content_mask(pixels: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels that are neither constant over the frames nor black (with one
    frame, nothing varies: then only black counts as border)."""
    hi = pixels.max(axis=0).astype(np.int16)
    lo = pixels.min(axis=0).astype(np.int16)
    if pixels.shape[0] == 1:
        return hi > CONSTANT_GREY
    return (hi - lo) > CONSTANT_GREY


def _span(share: np.ndarray) -> tuple[int, int] | None:
    idx = np.flatnonzero(share >= CONTENT_SHARE)
    return (int(idx[0]), int(idx[-1]) + 1) if idx.size else None


def content_box(case: Case) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) px, half-open: the box holding every row and column of the frames in
    which at least CONTENT_SHARE of the pixels are image (content_mask). A frame of nothing
    but borders raises CaseError."""
    frames = _frames(case)
    mask = content_mask(frames.pixels)
    cols = _span(mask.mean(axis=0))
    if cols is not None:
        rows = _span(mask[:, cols[0] : cols[1]].mean(axis=1))
    if cols is None or rows is None:
        raise CaseError(
            case.id, "image_source.frames", "no image found: every pixel is black or constant"
        )
    return cols[0], rows[0], cols[1], rows[1]


def parse_box(text: str) -> tuple[int, int, int, int]:
    """'x0,y0,x1,y1' -> the box (the command line's --crop)."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4:
        raise CaseError("--crop", None, f"{text!r}: give auto or x0,y0,x1,y1 (integer pixels)")
    return values  # type: ignore[return-value]


def check_box(box, width: int, height: int) -> tuple[int, int, int, int]:
    """The box as four ints, or CaseError saying what is wrong with it for a W x H frame."""
    try:
        x0, y0, x1, y1 = (int(v) for v in box)
    except (TypeError, ValueError):
        raise CaseError("crop", None, f"a box is (x0, y0, x1, y1) pixels, got {box!r}") from None
    if not (0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height):
        raise CaseError(
            "crop",
            None,
            f"box ({x0}, {y0}, {x1}, {y1}) is not inside the {width}x{height} px frames "
            "(need 0 <= x0 < x1 <= width, 0 <= y0 < y1 <= height)",
        )
    if x1 - x0 < MIN_BOX_PX or y1 - y0 < MIN_BOX_PX:
        raise CaseError(
            "crop", None, f"box ({x0}, {y0}, {x1}, {y1}) is under {MIN_BOX_PX} px a side"
        )
    return x0, y0, x1, y1


def crop_case(case: Case, box) -> Case:
    """A copy of `case` with its frames cut to `box` (x0, y0, x1, y1): the pixels, their
    matrices (pixel (u, v) of the crop is pixel (u + x0, v + y0) of the original, so nothing
    moves in the recording frame), the probe's width and depth, and the per-frame polygons.
    The pad keeps its axes; its origin moves along the beam by the mean shift of the
    contact points, so the cropped frames' skin line lies on the pad again, and its area is
    refitted around them. Targets, structures, text and any volume are kept."""
    from husp.cases.importers import fit_pad_area, probe_geometry_of

    frames = _frames(case)
    x0, y0, x1, y1 = check_box(box, frames.width, frames.height)
    shift = np.eye(4)
    shift[0, 3], shift[1, 3] = x0, y0
    cropped = Frames(
        pixels=np.ascontiguousarray(frames.pixels[:, y0:y1, x0:x1]),
        image_to_recording=frames.image_to_recording @ shift,
        timestamps_s=frames.timestamps_s,
        source_index=frames.source_index,
    )
    polygons = None
    if case.polygons is not None:
        polygons = {
            k: {
                name: [np.asarray(line, dtype=float) - (x0, y0) for line in lines]
                for name, lines in v.items()
            }
            for k, v in case.polygons.items()
        }
    pad = fit_pad_area(cropped, case.pad.pad_to_recording, case.pad.axis_words)
    provenance = dict(case.provenance)
    provenance["crop"] = {
        "box_px": [x0, y0, x1, y1],
        "from_px": [frames.width, frames.height],
    }
    return dataclasses.replace(
        case,
        frames=cropped,
        probe=probe_geometry_of(cropped),
        polygons=polygons,
        pad=pad,
        provenance=provenance,
    )
