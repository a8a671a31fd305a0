"""What the muscle and fascia figures of `husp bench realism` are made of:
`husp bench fascia_split --case CASE_DIR [--case ...] [--real SEQUENCE]`.

For each case's target images (the built images, as `husp bench realism` reads them) it
splits the two masks (husp/phantom/realism.phantom_masks):

- muscle, by structure: pixels, mean, median, mean/SD, the autocorrelation's FWHM axial and
  lateral (mm), and how wide and how deep the structure's mask lies in the image;
- fascia, by the border it lies on (the nearest muscle | the structure across the border):
  pixels, mean, mean/SD, the FWHMs, and its streaks (8-connected runs of the mask) with the
  longest ones' lengths across the image (mm);
- the fascia's streaks of 2 mm or more, for the real scan and each case: how many, their
  lengths (median, length-weighted), and the tilt of their 5 mm pieces (streak_tilts);

and, for the real scan and each case, the fascia's and muscle's lateral FWHM as measured
and with each row's own level along it taken out (`lateral_fwhm_rows_out`): a thin streak
lying flat along the image's rows reads its depth profile as a long lateral correlation
(each row of the mask runs at one depth in the streak), as the bone line did along rows
before it was measured along the line (docs/phantom.md §8, the fourth tuning); with the
rows' levels out, what is left is the texture along the streak. Not a band figure: a way to
tell how much of the lateral figure the sheets' course sets (how long they run level in
the image) and how much their echo's texture (docs/phantom.md §8, the tenth tuning).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage

from husp.cases.errors import CaseError
from husp.paths import shared_dir
from husp.phantom import realism


def rows_level_out(img: np.ndarray, mask: np.ndarray, mm_per_px: float) -> np.ndarray:
    """`img` with each row's local level along it over the mask's pixels (a running mean
    over realism's detrending length, 6 mm) taken out, + 128 (zero outside the mask)."""
    size = 2 * int(round(realism.DETREND_MM / mm_per_px)) + 1
    v, m = img.astype(float), mask.astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        level = ndimage.uniform_filter1d(v * m, size, axis=1) / ndimage.uniform_filter1d(
            m, size, axis=1
        )
    return np.where(mask, v - np.nan_to_num(level) + 128.0, 0.0)


def lateral_fwhm_rows_out(images: list[realism.Labelled], tissue: str) -> float:
    """The tissue's lateral autocorrelation FWHM (mm) as realism.acf_widths pools it, on the
    images with each row's level along it taken out (rows_level_out)."""
    sel = [im for im in images if im.masks.get(tissue) is not None and im.masks[tissue].any()]
    if not sel:
        return float("nan")
    masks = [im.masks[tissue] for im in sel]
    flat = [rows_level_out(im.pixels, m, im.mm_per_px) for im, m in zip(sel, masks, strict=True)]
    return realism.acf_widths(flat, masks, [im.mm_per_px for im in sel])[1]


#: the length across the image (mm) over which a streak's tilt is taken: the real scan's
#: median streak (5.1 mm), so a long streak and a short one are judged alike
TILT_PIECE_MM = 5.0


def streak_tilts(mask: np.ndarray, mm_per_px: float, min_mm: float = 2.0):
    """The mask's streaks (8-connected runs at least `min_mm` across): their lengths across
    the image (mm), and the tilts (deg, signed, + = deeper to the right) of their pieces
    TILT_PIECE_MM across (a streak's last piece shorter; a piece under `min_mm` dropped),
    each the least-squares line of its pixels' depth against column."""
    runs, _ = ndimage.label(mask, structure=np.ones((3, 3)))
    piece = max(2, int(round(TILT_PIECE_MM / mm_per_px)))
    least = int(round(min_mm / mm_per_px))
    lengths, tilts = [], []
    for i, sl in enumerate(ndimage.find_objects(runs), start=1):
        if sl is None or sl[1].stop - sl[1].start < least:
            continue
        lengths.append((sl[1].stop - sl[1].start) * mm_per_px)
        r, c = np.nonzero(runs[sl] == i)
        for c0 in range(0, int(c.max()) + 1, piece):
            sel = (c >= c0) & (c < c0 + piece)
            if not sel.any() or np.ptp(c[sel]) + 1 < least:
                continue
            slope = np.polyfit(c[sel].astype(float), r[sel].astype(float), 1)[0]
            tilts.append(float(np.degrees(np.arctan(slope))))
    return np.array(lengths), np.array(tilts)


def _figures(img: np.ndarray, m: np.ndarray, mm_per_px: float) -> str:
    v = img[m].astype(float)
    ax, lat = realism.acf_widths([img], [m], [mm_per_px]) if m.sum() >= 16 else (np.nan, np.nan)
    sd = v.std()
    ratio = v.mean() / sd if sd > 0 else np.inf
    return (f"{int(m.sum()):7d} px  mean {v.mean():5.1f}  median {np.median(v):4.0f}  "
            f"mean/SD {ratio:4.2f}  ACF {ax:4.2f} / {lat:4.2f} mm")  # fmt: skip


def border_of(labels: np.ndarray, fascia: np.ndarray, muscle_labels: list[int]):
    """For every fascia pixel: the label of the nearest muscle pixel and of the nearest
    pixel of another structure than that muscle (the border it lies on), as two arrays of
    the image's shape (0 off the mask)."""
    is_muscle = np.isin(labels, muscle_labels)
    if not is_muscle.any():
        z = np.zeros_like(labels)
        return z, z
    _, (ri, ci) = ndimage.distance_transform_edt(~is_muscle, return_indices=True)
    near = np.where(fascia, labels[ri, ci], 0)
    other = np.zeros_like(labels)
    for v in np.unique(near[fascia]):
        sel = fascia & (near == v)
        _, (ri, ci) = ndimage.distance_transform_edt(labels == v, return_indices=True)
        other[sel] = labels[ri, ci][sel]
    return near, other


def print_case(case, images) -> None:
    """images: (target id, realism.Labelled, label image) per target."""
    names = {i + 1: s.name for i, s in enumerate(case.structures)} | {0: "background"}
    muscles = [i + 1 for i, s in enumerate(case.structures) if s.kind == "muscle"]
    for tid, im, lab in images:
        s, px = im.mm_per_px, im.pixels
        mus, fas = im.masks["muscle"], im.masks["fascia"]
        print(f"  {tid}")
        for v in np.unique(lab[mus]):
            m = mus & (lab == v)
            rows, cols = np.nonzero(m)
            print(f"    muscle {names[int(v)][:30]:30s} {_figures(px, m, s)}  "
                  f"{(cols.max() - cols.min() + 1) * s:4.1f} mm wide, "
                  f"{rows.min() * s:4.1f}-{(rows.max() + 1) * s:4.1f} mm deep")  # fmt: skip
        near, other = border_of(lab, fas, muscles)
        pairs = sorted({(int(a), int(b)) for a, b in zip(near[fas], other[fas], strict=True)})
        pairs.sort(key=lambda p: -int((fas & (near == p[0]) & (other == p[1])).sum()))
        for a, b in pairs:
            m = fas & (near == a) & (other == b)
            runs, n = ndimage.label(m, structure=np.ones((3, 3)))
            lengths = sorted(((sl[1].stop - sl[1].start) * s for sl in ndimage.find_objects(runs)),
                             reverse=True)  # fmt: skip
            longest = ", ".join(f"{x:.1f}" for x in lengths[:4])
            print(f"    fascia {names[a][:22]:22s}| {names[b][:22]:22s} {_figures(px, m, s)}  "
                  f"{n} streaks, longest {longest} mm")  # fmt: skip


def _realism_tool():
    """bench/realism.py's readers (the same images and masks as `husp bench realism`)."""
    import runpy

    return runpy.run_path(str(Path(__file__).resolve().parent / "realism.py"))


def main(argv=None) -> int:
    tool = _realism_tool()
    DEFAULT_REAL, phantom_images, real_images = (
        tool["DEFAULT_REAL"], tool["phantom_images"], tool["real_images"]
    )  # fmt: skip
    ap = argparse.ArgumentParser(prog="husp bench fascia_split", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--case", type=Path, action="append", default=[], required=True,
                    help="a phantom case folder (repeatable)")  # fmt: skip
    ap.add_argument("--real", type=Path, default=None,
                    help=f"a PLUS sequence (default ../shared/{DEFAULT_REAL})")  # fmt: skip
    args = ap.parse_args(argv)
    seq = args.real or shared_dir() / DEFAULT_REAL
    try:
        reals, _ = real_images(seq, None, [5, 10, 15], (110, 230), (250, 550), None)
    except (CaseError, ValueError, OSError) as e:
        print(f"husp bench fascia_split: {e}", file=sys.stderr)
        return 2

    def lateral(images, tissue):
        st = realism.tissue_stats(images).get(tissue)
        return (st.acf_lateral_mm if st else np.nan), lateral_fwhm_rows_out(images, tissue)

    def course(images) -> str:
        parts = [streak_tilts(im.masks["fascia"], im.mm_per_px) for im in images
                 if im.masks.get("fascia") is not None]  # fmt: skip
        lengths = np.concatenate([p[0] for p in parts] or [np.zeros(0)])
        tilts = np.concatenate([p[1] for p in parts] or [np.zeros(0)])
        if not len(lengths):
            return "fascia streaks: none"
        return (f"fascia streaks >= 2 mm: {len(lengths)}, median {np.median(lengths):.1f} mm, "
                f"length-weighted {(lengths**2).sum() / lengths.sum():.1f} mm, longest "
                f"{lengths.max():.1f}; their {TILT_PIECE_MM:.0f} mm pieces' tilt: |median| "
                f"{np.median(np.abs(tilts)):.1f} deg, SD {tilts.std():.1f} deg")  # fmt: skip

    print("lateral ACF FWHM mm: as measured -> each row's level along it taken out")
    for tissue in ("fascia", "muscle"):
        a, b = lateral(reals, tissue)
        print(f"real {seq.name}: {tissue} {a:.2f} -> {b:.2f}")
    print(f"real {seq.name}: {course(reals)}")
    for case_dir in args.case:
        try:
            case, ims = phantom_images(case_dir)
        except (CaseError, OSError) as e:
            print(f"husp bench fascia_split: {case_dir}: {e}", file=sys.stderr)
            return 2
        labelled = [im for _, im, _, _ in ims]
        said = "; ".join(
            "{} {:.2f} -> {:.2f}".format(t, *lateral(labelled, t)) for t in ("fascia", "muscle")
        )
        print(f"\n{case.id}: {said}")
        print(f"  {course(labelled)}")
        print_case(case, [(tid, im, lab) for tid, im, _, lab in ims])
    return 0


if __name__ == "__main__":
    sys.exit(main())
