"""`husp bench fascia_split` (bench/fascia_split.py): the fascia's lateral autocorrelation
with each row's level taken out reads a streak's texture, not how long it runs flat; and
each fascia pixel is given the border it lies on."""

import runpy
from pathlib import Path

import numpy as np
from scipy import ndimage

from husp.phantom import realism

BENCH = runpy.run_path(str(Path(__file__).resolve().parents[1] / "bench" / "fascia_split.py"))
MM = 0.063


def _streak(rng, texture_fwhm_mm: float, width_mm: float = 38.0):
    """A flat bright streak (depth FWHM 0.4 mm, peak 200 grey over 30) across the image, its
    echo varying along it by 15 % in a texture correlated over `texture_fwhm_mm`, as
    realism.Labelled with the streak's pixels over 84 grey (the muscle's mean + 2 SD, as
    realism.bright_streaks keeps them) as the fascia mask; and the texture alone."""
    h, w = int(4.0 / MM), int(width_mm / MM)
    z = (np.arange(h) - h / 2) * MM
    profile = np.exp(-0.5 * (z / (0.4 / 2.3548)) ** 2)
    sig = texture_fwhm_mm / 2.3548 / MM
    tex = ndimage.gaussian_filter(rng.standard_normal((h, w)), (0.05 / MM, sig), mode="wrap")
    tex /= tex.std()
    img = np.clip(30 + 170 * profile[:, None] * (1 + 0.15 * tex), 0, 255)
    mask = np.broadcast_to(30 + 170 * profile[:, None] > 84, img.shape).copy()
    return realism.Labelled(img.astype(np.uint8), {"fascia": mask}, MM), tex, mask


def test_rows_level_out_reads_the_texture_along_a_flat_streak():
    """A flat streak's lateral FWHM as realism measures it is mostly its depth profile,
    each row of the mask lying at one depth in it, read as one long correlation (here it
    never falls to half within 6 mm: NaN, as the shoulder's flat sheath in the supraspinatus
    LAX view reads, at least 3x the texture's); with each row's level taken out it is the
    texture's own, within 20 % (0.94 against 1.07 mm, the texture alone over the same
    mask). The real scan's fascia reads 2.00 -> 0.98 mm so, the phantom's shoulder 2.98 ->
    1.21 (docs/phantom.md §8, the tenth tuning)."""
    rng = np.random.default_rng(4)
    im, tex, mask = _streak(rng, 0.8)
    measured = realism.tissue_stats([im])["fascia"].acf_lateral_mm
    rows_out = BENCH["lateral_fwhm_rows_out"]([im], "fascia")
    own = realism.acf_widths([tex], [mask], [MM])[1]
    assert abs(rows_out / own - 1) < 0.2, (rows_out, own)
    assert not measured < 3 * own, (measured, own)  # NaN (never falls to half) passes too


def test_border_of_names_the_muscle_and_what_lies_across_its_border():
    """Two muscles side by side over a tendon: a fascia pixel on the first muscle's border
    with the tendon is (muscle 1, tendon), on the border between the muscles (1, 2) or (2,
    1) by the nearer muscle."""
    lab = np.zeros((60, 80), np.uint8)
    lab[10:30, 5:40] = 1
    lab[10:30, 40:75] = 2
    lab[30:45, 5:75] = 3  # the tendon under both
    fascia = np.zeros(lab.shape, bool)
    fascia[29:32, 10:20] = True  # muscle 1 | tendon
    fascia[15:25, 39:41] = True  # muscle 1 | muscle 2
    near, other = BENCH["border_of"](lab, fascia, [1, 2])
    assert set(near[29:32, 10:20].ravel()) == {1} and set(other[29:32, 10:20].ravel()) == {3}
    assert near[20, 39] == 1 and other[20, 39] == 2
    assert near[20, 40] == 2 and other[20, 40] == 1
    assert not near[~fascia].any()


def test_streak_tilts_reads_each_pieces_tilt_and_the_streaks_lengths():
    """A streak 20 mm long tilted 7 deg, one level 3 mm long and a speck under 2 mm: two
    streaks of 20 and 3 mm; the tilted one's four 5 mm pieces at 7 deg, the level one at 0."""
    mm = 0.05
    mask = np.zeros((400, 600), bool)
    cols = np.arange(int(20 / mm))
    rows = (50 + np.tan(np.radians(7.0)) * cols).astype(int)
    mask[rows, cols] = True
    mask[rows + 1, cols] = True
    mask[300:302, 450 : 450 + int(3 / mm)] = True
    mask[350, 500:510] = True
    lengths, tilts = BENCH["streak_tilts"](mask, mm)
    assert sorted(np.round(lengths, 1)) == [3.0, 20.0]
    assert len(tilts) == 5
    assert np.sort(np.abs(tilts))[0] < 0.5
    assert np.allclose(np.sort(tilts)[1:], 7.0, atol=0.4)
