"""The muscles' borders undulate: a seeded, smooth displacement in depth of every border
between muscle, fat and the connective background, applied to the label volume once it is
rasterised, so the label (the contours) and the echo drawn from it stay one shape.

Real fasciae and epimysia are no smooth analytic surfaces: they undulate and break where
septa and vessels enter. The real scan's fascia streaks (BoneUltrasound_L14, frames
5/10/15, `husp bench fascia_split`) are 4.6 mm long (median) and their 5 mm pieces tilted
7.3 deg (median) about the image's rows, where the analytic borders run as one level line
across a 38 mm image (docs/phantom.md §8, the tenth tuning). The displacement is a
Gaussian random field (white noise under a Gaussian of UNDULATION_SIGMA_MM, SD sd): its
local slope has an SD of sd / (sqrt(2) UNDULATION_SIGMA_MM), its zero crossings
pi sqrt(2) UNDULATION_SIGMA_MM = 4.4 mm apart (the real streaks' median length) [both
chosen from the real scan's streaks; the field's form is judgement, no source measures
fascial waviness on this scale]. Only muscle, fat and the background move: tendons,
nerves, vessels, bones and the skin keep their analytic outlines (their own textures are
drawn in their primitives' coordinates); the field fades out above UNDULATION_FROM_MM (the
skin's layers as before) and within BONE_HOLD_MM of a bone.

On in the bundled build (UNDULATION_SD_MM). Tried first with bmode drawing the muscles'
speckle over their bounding box from the shared generator, it redrew every muscle's speckle
and every later texture (a moved border widened the box) and was left off; every random
field of the echo model is now drawn independent of where the labels lie, so the moved
borders change the echo at the borders alone (docs/phantom.md §8, the tenth and eleventh
tunings).
"""

from __future__ import annotations

import zlib

import numpy as np
from scipy import ndimage

from husp.phantom.shapes import Grid, box_of

#: SD of the borders' displacement in depth (mm): a median slope of 0.674 * 0.25 / 1.41 =
#: 0.12, 6.8 deg, against the real streaks' 7.3 deg (docs/phantom.md §8, the tenth tuning;
#: kept by the eleventh on the ten cases' streaks)
UNDULATION_SD_MM = 0.25
#: the Gaussian (SD, mm) that smooths the field: correlated over ~sqrt(2) times this
UNDULATION_SIGMA_MM = 1.0
#: the field is zero above this depth and full from UNDULATION_FROM_MM + 1.5 mm down
UNDULATION_FROM_MM = 1.5
#: within this distance of a bone (mm) the field is held at 0, fading in over the next 1 mm
BONE_HOLD_MM = 1.0
#: the kinds whose borders with each other move (with the background, label 0)
MOVING_KINDS = ("muscle", "fat")


def displacement_mm(grid: Grid, seed: int, sd_mm: float | None = None) -> np.ndarray:
    """The field (mm, + = deeper) over the grid, float32, reproducible by seed, its SD
    `sd_mm` (default UNDULATION_SD_MM)."""
    sd_mm = UNDULATION_SD_MM if sd_mm is None else sd_mm
    rng = np.random.default_rng(seed)
    field = rng.standard_normal(grid.shape, dtype=np.float32)
    field = ndimage.gaussian_filter(field, UNDULATION_SIGMA_MM / grid.spacing_mm, mode="wrap")
    field *= np.float32(sd_mm / max(float(field.std()), 1e-12))
    np.clip(field, -4.0 * sd_mm, 4.0 * sd_mm, out=field)
    z = grid.axis(2)
    fade = np.clip((z - UNDULATION_FROM_MM) / 1.5, 0.0, 1.0).astype(np.float32)
    return field * fade[None, None, :]


def seed_of(name: str) -> int:
    """A phantom's own seed from its name (stable across runs and machines)."""
    return zlib.crc32(name.encode("utf-8"))


def near_bone_fade(bone: np.ndarray, grid: Grid) -> np.ndarray:
    """0 within BONE_HOLD_MM of a bone, rising smoothly to 1 over the next 1 mm: what lies on
    a bone keeps the bone's course (the periosteum's attachment)."""
    r = max(1, int(round(BONE_HOLD_MM / grid.spacing_mm)))
    held = ndimage.maximum_filter(bone.astype(np.uint8), size=2 * r + 1).astype(np.float32)
    ramp = 2 * max(1, int(round(1.0 / grid.spacing_mm))) + 1
    return np.clip(1.0 - 2.0 * ndimage.uniform_filter(held, ramp), 0.0, 1.0)


def undulate(
    labels: np.ndarray,
    grid: Grid,
    moving: np.ndarray,
    seed: int,
    bone: np.ndarray | None = None,
    sd_mm: float | None = None,
) -> np.ndarray:
    """The label volume with its moving labels' borders displaced in depth: each voxel takes
    the label found `displacement` mm above it, where both it and that label move
    (`moving`: bool per label value, 0 = background), the field held at 0 by a bone
    (`bone`: its voxels, near_bone_fade). Every other voxel is as before."""
    sd_mm = UNDULATION_SD_MM if sd_mm is None else sd_mm
    if sd_mm <= 0.0:
        return labels.copy()
    d = displacement_mm(grid, seed, sd_mm)
    if bone is not None and bone.any():
        d *= near_bone_fade(bone, grid)
    shift = np.rint(d / grid.spacing_mm).astype(np.int32)
    del d
    k = np.arange(grid.shape[2], dtype=np.int32)[None, None, :]
    src = np.clip(k - shift, 0, grid.shape[2] - 1)
    del shift
    moved = np.take_along_axis(labels, src, axis=2)
    del src
    keep = ~(moving[labels] & moving[moved])
    moved[keep] = labels[keep]
    return moved


def inside_own_boxes(moved: np.ndarray, labels: np.ndarray, grid: Grid, structures) -> None:
    """Undo, in place, a move that takes a structure past its primitives' boxes (shapes.box_of,
    where bmode draws its texture and its sheath): there its border stays where it was. Rare
    (the deltoid: 4 in 10,000 of its voxels), and it keeps every texture's box as before."""
    for st in structures:
        if st.kind not in MOVING_KINDS:
            continue
        cover = np.zeros(grid.shape, bool)
        for prim in st.parts:
            box = box_of(grid, prim)
            if box is not None:
                cover[box] = True
        stray = (moved == st.label) & ~cover
        moved[stray] = labels[stray]
