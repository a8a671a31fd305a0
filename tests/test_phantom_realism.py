"""The realism statistics (husp/phantom/realism.py) on synthetic images whose answers are
known: Gaussian profiles, fully developed speckle of a known PSF, a bone line of known depth
and thickness under a brighter superficial streak, shifted histograms."""

import numpy as np
import pytest
from scipy import ndimage

from husp.phantom import realism

MM = 0.05  # mm per pixel of the synthetic images


def _speckle(shape, sig_ax_px, sig_lat_px, seed=0):
    """Complex field of fully developed speckle: white circular Gaussian scatterers
    convolved with a Gaussian amplitude PSF of sigma (axial, lateral) pixels."""
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    f = ndimage.gaussian_filter(w.real, (sig_ax_px, sig_lat_px)) + 1j * ndimage.gaussian_filter(
        w.imag, (sig_ax_px, sig_lat_px)
    )
    return f


def test_fwhm_of_a_gaussian_profile():
    x = np.arange(-50, 51)
    sigma = 7.3
    prof = np.exp(-(x**2) / (2 * sigma**2))
    assert realism.fwhm_of_profile(prof, 0.1) == pytest.approx(2.3548 * sigma * 0.1, rel=0.01)
    assert np.isnan(realism.fwhm_of_profile(np.ones(21), 0.1))  # never falls to half


def test_speckle_autocorrelation_widths_are_the_psf_widths():
    """The intensity of speckle made by an amplitude PSF exp(-d^2 / 2 sigma^2) has the
    autocovariance |exp(-d^2 / 4 sigma^2)|^2 = exp(-d^2 / 2 sigma^2): FWHM 2.355 sigma."""
    sa, sl = 2.0, 6.0
    inten = np.abs(_speckle((500, 700), sa, sl)) ** 2
    mask = np.ones(inten.shape, bool)
    ax, lat = realism.acf_widths([inten], [mask], [MM])
    assert ax == pytest.approx(2.3548 * sa * MM, rel=0.1)
    assert lat == pytest.approx(2.3548 * sl * MM, rel=0.1)


def test_autocorrelation_counts_only_pairs_inside_an_irregular_mask():
    """A disc of speckle inside a bright, smooth surround: the widths are the speckle's,
    not the disc's outline's."""
    inten = np.abs(_speckle((400, 400), 2.0, 5.0, seed=1)) ** 2
    yy, xx = np.mgrid[:400, :400]
    disc = (yy - 200) ** 2 + (xx - 200) ** 2 < 150**2
    img = np.where(disc, inten, 50.0 * inten.mean())
    ax, lat = realism.acf_widths([img], [disc], [MM])
    assert ax == pytest.approx(2.3548 * 2.0 * MM, rel=0.12)
    assert lat == pytest.approx(2.3548 * 5.0 * MM, rel=0.12)


def test_a_correlation_longer_than_the_lag_window_is_counted_not_dropped():
    """Two images pooled: short speckle, and speckle whose lateral FWHM (2.355 x 120 px x
    0.05 mm = 14 mm; 13 once the local mean is out) outlasts the 6 mm lag window. The long
    one is measured over longer lags and counted: dropped, the pooled lateral width would
    read the short one's alone."""
    short = np.abs(_speckle((300, 600), 2.0, 5.0, seed=4)) ** 2
    long_ = np.abs(_speckle((300, 1200), 2.0, 120.0, seed=5)) ** 2
    ones = [np.ones(short.shape, bool), np.ones(long_.shape, bool)]
    _, alone = realism.acf_widths([long_], [ones[1]], [MM])
    assert alone == pytest.approx(2.3548 * 120.0 * MM, rel=0.25)
    _, pooled = realism.acf_widths([short, long_], ones, [MM, MM])
    assert pooled > 3.0  # the short one alone: 0.59 mm


def test_rayleigh_envelope_mean_over_sd():
    env = np.abs(_speckle((400, 400), 1.5, 3.0, seed=2))
    grey = np.clip(env * (60.0 / env.mean()), 0, 255).astype(np.uint8)
    im = realism.Labelled(grey, {"muscle": np.ones(grey.shape, bool)}, MM)
    st = realism.tissue_stats([im])["muscle"]
    assert st.mean_over_sd == pytest.approx(1.91, abs=0.08)
    assert st.mean == pytest.approx(60.0, abs=1.0)
    assert st.histogram.sum() == pytest.approx(1.0)


def _bone_scene(seed=3):
    """Speckle of grey ~40, a superficial bright streak (200) over a third of the width
    at 5 mm, and a bone line at 20 mm (Gaussian depth profile of FWHM 0.8 mm, peak 220)
    with a dark shadow (grey ~4) under it."""
    h, w = 600, 600
    env = np.abs(_speckle((h, w), 1.0, 3.0, seed=seed))
    img = 40.0 * env / env.mean()
    rows = np.arange(h)[:, None] * MM
    line_mm = 20.0
    img = np.where(rows > line_mm, img * 0.1, img)
    sig = 0.8 / 2.3548
    img = img + 220.0 * np.exp(-((rows - line_mm) ** 2) / (2 * sig**2)) * np.ones((1, w))
    streak = np.exp(-((rows - 5.0) ** 2) / (2 * (0.1) ** 2)) * (np.arange(w) < w // 3)
    img = img + 200.0 * streak
    return np.clip(img, 0, 255).astype(np.uint8), line_mm


def test_bone_line_found_below_a_brighter_streak():
    img, line_mm = _bone_scene()
    line = realism.refine_to_peak(img, realism.find_bone_line(img, MM), MM)
    found = line[np.isfinite(line)]
    assert found.size > 0.8 * img.shape[1]
    assert np.abs(found * MM - line_mm).max() <= 0.2  # a quarter of its FWHM
    assert realism.line_thickness_mm(img, line, MM) == pytest.approx(0.8, rel=0.15)


def test_shadow_contrast_and_masks_from_the_line():
    img, line_mm = _bone_scene()
    im = realism.real_masks(img, MM, muscle_rows=(200, 360), muscle_cols=(0, 600))
    st = realism.tissue_stats([im])
    # speckle above (~40) over a shadow at a tenth of it: (1 - 0.1) / (1 + 0.1)
    assert st["shadow"].extra["shadow contrast"] == pytest.approx(0.9 / 1.1, abs=0.05)
    assert st["bone surface"].mean > 150
    assert st["bone surface"].extra["line thickness mm"] == pytest.approx(0.8, rel=0.15)
    # the streak at 5 mm is fascia-bright; nothing below the bone is fascia
    rows = np.nonzero(im.masks["fascia"].any(axis=1))[0] * MM
    assert rows.size and rows.max() < line_mm


def test_the_real_line_is_taken_at_its_peak_over_a_long_glow():
    """A cortex whose echo glows on for 3 mm under its peak (as the real humeral line's
    does, docs/phantom.md §8, the tenth tuning): the finder's row (the deepest bright row
    with nothing bright under it) lies in the glow, over 1 mm under the peak, and the real
    scan's masks take the line at the peak (by default: REAL_LINE_SEARCH_MM), not at a
    1 mm window's edge on the glow's slope (the reference up to the tenth tuning)."""
    h, w = 600, 600
    env = np.abs(_speckle((h, w), 1.0, 3.0, seed=5))
    rows = np.arange(h)[:, None] * MM
    line_mm = 20.0
    img = np.where(rows > line_mm, 0.1, 1.0) * 40.0 * env / env.mean()
    sig = 0.3 / 2.3548
    img = img + 200.0 * np.exp(-((rows - line_mm) ** 2) / (2 * sig**2)) * np.ones((1, w))
    glow = np.where(rows > line_mm, 10 ** (-6.0 * (rows - line_mm) / 20.0), 0.0)
    img = np.clip(img + 200.0 * glow * np.ones((1, w)), 0, 255).astype(np.uint8)
    raw = realism.find_bone_line(img, MM)
    assert np.nanmedian(raw) * MM - line_mm > 1.0  # the finder's row is in the glow
    im = realism.real_masks(img, MM, muscle_rows=(200, 300), muscle_cols=(0, 600))
    assert realism.line_at_peak(im) > 0.95
    line = im.bone_line
    found = line[np.isfinite(line)]
    assert found.size > 0.8 * w
    assert np.abs(found * MM - line_mm).max() <= 0.15  # three pixels
    # a 1 mm window stops on the glow's slope
    short = realism.refine_to_peak(img, raw, MM, 1.0)
    assert np.nanmedian(short) * MM - line_mm > 0.2


def test_phantom_masks_come_from_the_labels():
    h, w = 400, 300
    lab = np.zeros((h, w), np.uint8)
    lab[:200] = 1  # muscle
    lab[200:250] = 2  # another muscle: a fascia between them at row 200
    lab[300:] = 3  # bone from 15 mm
    lab[:200, 150:] = 4  # a third muscle beside the first: a border along the beam
    rng = np.random.default_rng(3)
    img = rng.integers(20, 41, (h, w)).astype(np.uint8)  # muscle's speckle
    img[198:203] = 150  # the borders that face the beam echo as bright streaks
    img[248:253] = 150
    img[300:303] = 200
    img[303:] = 2
    kinds = {1: "muscle", 2: "muscle", 3: "bone", 4: "muscle"}
    im = realism.phantom_masks(img, lab, kinds, MM)
    fascia_rows = np.nonzero(im.masks["fascia"].any(axis=1))[0]
    assert {200, 250} <= set(fascia_rows)
    # the border along the beam, as dim as the muscle beside it, is no streak: not fascia
    assert not im.masks["fascia"][20:190, 140:160].any()
    assert im.masks["fascia"][200, 10:290].all()
    assert not im.masks["muscle"][195:205].any()  # 0.5 mm inside each muscle only
    assert np.all(np.abs(im.bone_line - 301) <= 1)
    shadow_rows = np.nonzero(im.masks["shadow"].any(axis=1))[0] * MM
    assert shadow_rows.min() >= 15.0 + realism.SHADOW_MM[0] - 2 * MM


def test_emd_of_shifted_histograms_is_the_shift():
    rng = np.random.default_rng(4)
    a = np.clip(rng.normal(80, 10, 100000), 0, 255).astype(np.uint8)
    h1, h2 = realism.histogram(a), realism.histogram(a + 10)
    assert realism.emd_grey(h1, h2) == pytest.approx(10.0, abs=0.05)
    assert realism.emd_grey(h1, h1) == pytest.approx(0.0, abs=1e-6)


def test_relative_difference():
    assert realism.relative_difference(1.2, 1.0) == pytest.approx(0.2)
    assert realism.relative_difference(0.8, -1.0) == pytest.approx(1.8)
    assert np.isnan(realism.relative_difference(1.0, 0.0))
    assert np.isnan(realism.relative_difference(float("nan"), 1.0))


def _line_image(slope_rows_per_col: float, seed: int = 8):
    """A bright line (Gaussian depth profile, 1.5 mm FWHM) 12 mm deep under dim speckle,
    its brightness along it a smooth texture whose autocorrelation FWHM is known, sloping
    by `slope_rows_per_col`; the phantom's masks from its labels (bone below the line)."""
    h, w = 400, 600
    rng = np.random.default_rng(seed)
    s_px = 6.0  # the texture's kernel SD: ACF FWHM = 2.3548 * sqrt(2) * s_px
    g = ndimage.gaussian_filter1d(rng.standard_normal(w + 200), s_px, mode="wrap")[100:-100]
    tex = np.exp(0.1 * g / g.std())
    cols = np.arange(w)
    top = 240 - slope_rows_per_col * (cols - w / 2)
    rows = np.arange(h)[:, None]
    sd = 1.5 / MM / 2.3548
    img = (
        20
        + rng.integers(0, 6, (h, w))
        + 160 * tex[None, :] * np.exp(-0.5 * ((rows - top[None, :] - sd) / sd) ** 2)
    )
    lab = np.where(rows >= np.round(top)[None, :], 2, 1).astype(np.uint8)
    im = realism.phantom_masks(
        np.clip(img, 0, 255).astype(np.uint8), lab, {1: "muscle", 2: "bone"}, MM
    )
    return im, 2.3548 * np.sqrt(2.0) * s_px * MM


def test_bone_line_lateral_acf_is_taken_along_the_line():
    """A gently sloping line (the radius in a long-axis view: 15 rows over 200 columns) reads
    the same lateral correlation as a flat one: along image rows a row crosses the line's
    depth profile over many mm, and read 9 mm where the echo's own was 1.6 mm."""
    flat, want = _line_image(0.0)
    sloped, _ = _line_image(0.075)
    a = realism.tissue_stats([flat])["bone surface"].acf_lateral_mm
    b = realism.tissue_stats([sloped])["bone surface"].acf_lateral_mm
    assert a == pytest.approx(want, rel=0.2)
    assert b == pytest.approx(a, rel=0.15)
