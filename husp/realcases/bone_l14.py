"""Make the bundled real case `bone-surface-l14` from the PLUS toolkit's BoneUltrasound_L14
recording (../shared/data/plus, BSD-3-Clause): a real B-mode sweep of muscle layers over
a bone surface, 21 frames of 820 x 616 px at 0.085 mm/px, tracked.

    .venv/bin/python -m husp.realcases.bone_l14 [--shared DIR]

rewrites husp/realcases/bone-surface-l14/ (case.json, frames.npz, polygons.json; the
teaching texts there are kept as written). The steps are the ones an author takes with
`husp import`: import with the recording's calibration, crop to the image (content_box),
place on the body (place_on_body), then the structures' contours found on every frame
(bone_surface_line, fascia_line) and targets at the frames that show what each target
teaches. Every other frame is kept (0.8 mm apart along the 8 mm sweep) so the case stays
small (docs/importing.md gives its size).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
from scipy import ndimage

from husp.cases import Structure, Target, Teaching, save_case
from husp.cases.crop import content_box, crop_case
from husp.cases.engine import ImageEngine
from husp.cases.format import Case, load_case
from husp.cases.importers import import_recording
from husp.cases.placement import place_on_body

CASE_ID = "bone-surface-l14"
HERE = Path(__file__).resolve().parent
CASE_DIR = HERE / CASE_ID
RECORDING = ("data", "plus", "TestImages", "BoneUltrasound_L14.igs.mha")
CONFIG = ("data", "plus", "ConfigFiles", "BoneUltrasound_L14_config.xml")
KEEP_EVERY = 2  # frames kept: 0, 2, ... 20
BONE, MUSCLE = "bone surface", "muscle layer"
#: a column belongs to the bone line where the line is at least this share of its
#: 90th-percentile brightness (the bright arc; its ends fade into the shadowed sides)
BONE_SHARE = 0.45
# targets: (id, title, description, kept-frame index) -- chosen from the frames' bone line
# (make_case prints each frame's line brightness and apex)
TARGETS = (
    (
        "bone-short-axis",
        "The bone surface in the middle of the sweep",
        "The bright curved bone line under the muscle, its dark acoustic shadow below it.",
        5,
    ),
    (
        "bone-line-brightest",
        "The brightest bone line",
        "The start of the sweep, where the beam meets the bone surface most squarely: the "
        "bone line is at its brightest and sharpest.",
        0,
    ),
    (
        "bone-line-fading",
        "The bone line fades",
        "Further along the sweep the probe tilts the other way: the same bone line is "
        "dimmer, the echo no longer comes straight back.",
        8,
    ),
)


def _smooth(img: np.ndarray) -> np.ndarray:
    return ndimage.gaussian_filter(img.astype(np.float64), 2.5)


def _ridge(score: np.ndarray, max_step: int = 2) -> np.ndarray:
    """The row in each column of the path across the image with the highest total score
    whose row changes by at most `max_step` px from one column to the next (dynamic
    programming)."""
    h, w = score.shape
    rows = np.arange(h)
    acc = score[:, 0].copy()
    back = np.zeros((h, w), dtype=np.int64)
    for j in range(1, w):
        best = np.full(h, -np.inf)
        arg = np.zeros(h, dtype=np.int64)
        for d in range(-max_step, max_step + 1):
            shifted = np.full(h, -np.inf)
            if d >= 0:
                shifted[d:] = acc[: h - d]
            else:
                shifted[:d] = acc[-d:]
            better = shifted > best
            best[better] = shifted[better]
            arg[better] = (rows - d)[better]
        acc = best + score[:, j]
        back[:, j] = arg
    path = np.zeros(w, dtype=np.int64)
    path[-1] = int(np.argmax(acc))
    for j in range(w - 1, 0, -1):
        path[j - 1] = back[path[j], j]
    return path


def band_below(im: np.ndarray, near_px: int, far_px: int) -> np.ndarray:
    """(H, W): the mean of each pixel's column from near_px to far_px below it."""
    h, w = im.shape
    cs = np.vstack([np.zeros((1, w)), np.cumsum(im, axis=0)])
    a = np.clip(np.arange(h) + near_px, 0, h)
    b = np.clip(np.arange(h) + far_px, 0, h)
    return (cs[b] - cs[a]) / np.maximum(b - a, 1)[:, None]


def bone_surface_line(img: np.ndarray, mm_per_px: float) -> tuple[np.ndarray, np.ndarray]:
    """The bone line of one frame: (columns, rows) of the bright line over a dark band (its
    shadow), deeper than 15 mm, traced as one smooth path; the columns where the line is
    bright (BONE_SHARE), longest run."""
    im = _smooth(img)
    near, far = int(3 / mm_per_px), int(10 / mm_per_px)
    score = im - 1.5 * band_below(im, near, far)
    score[: int(15 / mm_per_px)] = -1e9
    score[im.shape[0] - far :] = -1e9
    rows = _ridge(score)
    peak = im[rows, np.arange(im.shape[1])]
    ok = peak > BONE_SHARE * np.percentile(peak, 90)
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(int), 0]))
    runs = list(zip(edges[::2], edges[1::2], strict=True))
    a, b = max(runs, key=lambda r: r[1] - r[0])
    cols = np.arange(a, b)
    return cols, rows[a:b]


def fascia_line(img: np.ndarray, mm_per_px: float, cols: np.ndarray) -> np.ndarray:
    """The rows, over `cols`, of the bright fascia line over the muscle: the brightest
    smooth path 4-12 mm under the skin."""
    im = _smooth(img)
    score = np.full(im.shape, -1e9)
    lo, hi = int(4 / mm_per_px), int(12 / mm_per_px)
    score[lo:hi] = im[lo:hi]
    return _ridge(score, max_step=1)[cols]


def _polyline(cols, rows, step: int = 6) -> np.ndarray:
    keep = np.r_[np.arange(0, len(cols), step), len(cols) - 1]
    return np.stack([cols[keep], rows[keep]], axis=1).astype(np.float64)


def contours(case: Case) -> dict[int, dict[str, list[np.ndarray]]]:
    """Per frame: the bone surface (an open line) and the muscle layer between the fascia
    line and the bone surface (a closed outline over the bone's columns)."""
    s = case.probe.mm_per_px
    out = {}
    for k, img in enumerate(case.frames.pixels):
        cols, rows = bone_surface_line(img, s)
        top = fascia_line(img, s, cols)
        bone = _polyline(cols, rows)
        upper = _polyline(cols, top)
        # the muscle ends 1 mm above the bone line, so both outlines show there
        lower = _polyline(cols, np.maximum(rows - int(1 / s), top + 1))
        muscle = np.vstack([upper, lower[::-1], upper[:1]])
        out[k] = {BONE: [bone], MUSCLE: [muscle]}
    return out


def _teaching() -> Teaching:
    texts = {
        n: (CASE_DIR / "teaching" / f"{n}.md").read_text(encoding="utf-8")
        for n in (
            "anatomy",
            "reading",
            "mistakes",
        )
    }
    return Teaching(**texts)


def make_case(shared: Path) -> Case:
    case, _ = import_recording(shared.joinpath(*RECORDING), shared.joinpath(*CONFIG), False)
    case = crop_case(case, content_box(case))
    f = case.frames
    keep = np.arange(0, f.count, KEEP_EVERY)
    frames = dataclasses.replace(
        f,
        pixels=np.ascontiguousarray(f.pixels[keep]),
        image_to_recording=f.image_to_recording[keep],
        timestamps_s=f.timestamps_s[keep],
        source_index=f.source_index[keep],
    )
    case = dataclasses.replace(case, frames=frames)
    # the probe slid along the limb with the image across it (the bone in cross-section):
    # the recording says neither where nor which way, so the sweep is taken as distal
    case = place_on_body(case, "thigh", "right", "distal")
    case.polygons = contours(case)
    engine = ImageEngine(case, source="frame")
    case.structures = [
        Structure(BONE, "bone", "#ffe066", description="The bright line of the bone's surface."),
        Structure(
            MUSCLE,
            "muscle",
            "#ff6b6b",
            description="Muscle between the fascia line and the bone surface.",
        ),
    ]
    case.targets = [
        Target(tid, title, engine.frame_pose(k), 1.5, 6.0, [BONE], text)
        for tid, title, text, k in TARGETS
    ]
    case.id = CASE_ID
    case.title = "Bone surface under muscle (real scan)"
    case.description = (
        "A real ultrasound sweep (PLUS toolkit, BoneUltrasound_L14): muscle layers over a "
        "curved bone surface and its acoustic shadow. Where on the body it was recorded "
        "is not known; the app shows it on the thigh."
    )
    case.teaching = _teaching()
    case.provenance = {
        "derived_from": "PLUS toolkit test data TestImages/BoneUltrasound_L14.igs.mha with "
        "ConfigFiles/BoneUltrasound_L14_config.xml (BSD 3-Clause, (c) the PLUS toolkit "
        "authors; NOTICE)",
        "maker": "husp.realcases.bone_l14",
        "kept_frames": keep.tolist(),
        "crop": case.provenance.get("crop"),
        "placement": case.provenance.get("placement"),
        "chain": case.provenance.get("report", {}).get("chain"),
    }
    return case


def main(argv: list[str] | None = None) -> int:
    from husp import REPO_ROOT

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shared", default=str(REPO_ROOT.parent / "shared"))
    args = p.parse_args(argv)
    case = make_case(Path(args.shared))
    save_case(case, CASE_DIR, overwrite=True)
    load_case(CASE_DIR)
    size = sum(q.stat().st_size for q in CASE_DIR.rglob("*") if q.is_file())
    print(f"wrote {CASE_DIR} ({size / 1e6:.2f} MB)")
    for t in case.targets:
        print(f"  target {t.id}: {t.pose}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
