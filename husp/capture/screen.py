"""The scanner's screen: where the image is, what on it is not image, and its pixel size.

A frame grabber gives the whole screen: the B-mode image plus the scanner's menus, text,
icons and depth scale. The image is the largest region with speckle texture (local grey
level spread) or with grey levels that change over the first frames (the wiggle), where
the menus are flat and still; `--region x,y,w,h` corrects it. Inside that region, the
scanner's overlays (text, markers, icons: small flat-bright blobs outside the textured
sector, and coloured blobs anywhere: colour is never B-mode) are masked to black. The
pixel spacing comes from the depth the user reads on the screen (`--depth-mm`: the
region's height spans it) or from two points on the scanner's depth scale and the
millimetres between them (`--scale-points`, `--scale-mm`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

TEXTURE_WINDOW = 7  # px: the window of the local grey-level spread
TEXTURE_MIN_STD = 4.0  # grey levels: below it a patch is flat (menus, background)
SATURATION_MIN = 60  # max - min channel: a coloured overlay (markers, icons)
CHANGE_MIN = 8  # grey levels: a pixel that changes more than this shows the image
BRIGHT_MIN = 200  # grey level of text and the scale's marks
BLOB_MAX_FRACTION = 0.05  # an overlay blob is smaller than this share of the region


class ScreenError(ValueError):
    """A region, scale or spacing that cannot be used (the message says why)."""


@dataclass(frozen=True)
class Region:
    x: int
    y: int
    w: int
    h: int

    @classmethod
    def parse(cls, text: str) -> Region:
        try:
            x, y, w, h = (int(v) for v in text.split(","))
        except ValueError:
            raise ScreenError(f"--region {text!r}: give x,y,w,h in whole pixels") from None
        if x < 0 or y < 0 or w < 2 or h < 2:
            raise ScreenError(f"--region {text!r}: x, y >= 0 and w, h >= 2")
        return cls(x, y, w, h)

    def check_inside(self, width: int, height: int) -> None:
        if self.x + self.w > width or self.y + self.h > height:
            raise ScreenError(
                f"region {self.as_text()} does not fit the {width}x{height} px screen"
            )

    def crop(self, img: np.ndarray) -> np.ndarray:
        return img[self.y : self.y + self.h, self.x : self.x + self.w]

    def as_text(self) -> str:
        return f"{self.x},{self.y},{self.w},{self.h}"


def grey(img: np.ndarray) -> np.ndarray:
    """uint8 grey of an RGB (H, W, 3) or grey (H, W) frame."""
    if img.ndim == 2:
        return img.astype(np.uint8, copy=False)
    return img[..., :3].mean(axis=2).round().astype(np.uint8)


def _local_std(g: np.ndarray) -> np.ndarray:
    g = g.astype(np.float64)
    m = ndimage.uniform_filter(g, TEXTURE_WINDOW)
    m2 = ndimage.uniform_filter(g * g, TEXTURE_WINDOW)
    return np.sqrt(np.maximum(m2 - m * m, 0.0))


def _saturated(img: np.ndarray) -> np.ndarray:
    if img.ndim == 2:
        return np.zeros(img.shape, bool)
    c = img[..., :3].astype(np.int16)
    return (c.max(axis=2) - c.min(axis=2)) >= SATURATION_MIN


def _textured(img: np.ndarray) -> np.ndarray:
    """Pixels in speckle: spread out grey levels, not a coloured overlay, as one filled
    blob per connected area."""
    tex = (_local_std(grey(img)) >= TEXTURE_MIN_STD) & ~_saturated(img)
    # the window spreads texture half its width past an edge: take that back
    tex = ndimage.binary_erosion(tex, iterations=TEXTURE_WINDOW // 2)
    tex = ndimage.binary_opening(tex, iterations=2)  # thin text strokes are not speckle
    return ndimage.binary_fill_holes(tex)  # dark vessels inside the image are image too


def _largest(mask: np.ndarray) -> np.ndarray | None:
    lab, n = ndimage.label(mask)
    if n == 0:
        return None
    sizes = ndimage.sum_labels(mask, lab, index=np.arange(1, n + 1))
    return lab == (int(np.argmax(sizes)) + 1)


def find_region(frames: list[np.ndarray]) -> Region:
    """The bounding box of the largest area of the screen that shows an image in the first
    frames of a capture: speckle texture in any of them, or grey levels that change between
    them (during the wiggle the image changes, the menus do not; so a shadow, flat black
    in one frame, is found as image when it moves)."""
    greys = np.stack([grey(f) for f in frames]).astype(np.int16)
    changing = (greys.max(axis=0) - greys.min(axis=0)) >= CHANGE_MIN
    changing = ndimage.binary_opening(changing, iterations=2)
    blob = _largest(ndimage.binary_fill_holes(_textured(frames[0]) | changing))
    if blob is None or blob.sum() < 64:
        raise ScreenError(
            "no image region found on the screen (no speckle texture): give --region x,y,w,h"
        )
    ys, xs = np.nonzero(blob)
    return Region(
        int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)
    )


def overlay_mask(region_img: np.ndarray) -> np.ndarray:
    """True where the cropped region shows the scanner's overlays, not the image: small
    saturated or flat-bright blobs outside the textured sector (computed once, from the
    first frame: the overlays stay where they are)."""
    sector = _largest(_textured(region_img))
    inside = sector if sector is not None else np.zeros(region_img.shape[:2], bool)
    g = grey(region_img)
    flat_bright = (g >= BRIGHT_MIN) & (_local_std(g) < 2 * TEXTURE_MIN_STD) | (g >= 250)
    # colour is never B-mode: a saturated blob is an overlay wherever it is
    candidates = _saturated(region_img) | (flat_bright & ~inside)
    candidates = ndimage.binary_dilation(candidates, iterations=1)
    lab, n = ndimage.label(candidates)
    if n == 0:
        return np.zeros(g.shape, bool)
    sizes = ndimage.sum_labels(candidates, lab, index=np.arange(1, n + 1))
    small = np.concatenate([[False], sizes <= BLOB_MAX_FRACTION * g.size])
    return small[lab] & (~inside | _saturated(region_img))


def spacing_from_depth(depth_mm: float, region: Region) -> float:
    """mm per pixel when the region's rows span `depth_mm` (skin at the top row)."""
    if not np.isfinite(depth_mm) or depth_mm <= 0:
        raise ScreenError(f"--depth-mm {depth_mm}: must be a positive number of mm")
    return float(depth_mm) / (region.h - 1)


def spacing_from_scale(points: str, scale_mm: float) -> float:
    """mm per pixel from two points on the depth scale (screen pixels, `x1,y1,x2,y2`) that
    are `scale_mm` apart."""
    try:
        x1, y1, x2, y2 = (float(v) for v in points.split(","))
    except ValueError:
        raise ScreenError(f"--scale-points {points!r}: give x1,y1,x2,y2 in pixels") from None
    d = float(np.hypot(x2 - x1, y2 - y1))
    if d < 2:
        raise ScreenError(f"--scale-points {points!r}: the two points must be apart")
    if not np.isfinite(scale_mm) or scale_mm <= 0:
        raise ScreenError(f"--scale-mm {scale_mm}: must be a positive number of mm")
    return float(scale_mm) / d
