"""The compiled PSF (firmware/render/husp_psf.c through husp/scanner/psf.py) against its
numpy reference, husp.scanner.synthesis.point_spread (docs/image-engine.md §2d stage 3).

Tolerance: 2e-5 of the reference field's RMS at every pixel. The two differ by float32
rounding (the reference's FFTs, the passes' sums: ~1e-6 of the RMS) and by the lateral
taps cut at 5 sigma (a Gaussian's tails there weigh under 6e-7) or at the reference's own
padding (a narrow row's); a dropped term -- the noise, the axial pass, a row's own
kernel, the normalisation -- moves pixels by 1e-2 to 1 of the RMS. Both lateral ways of
the compiled path are checked: the sums over taps and the FFT (psf.LATERAL_FFT_TAPS)."""

import numpy as np
import pytest

from husp.cases import kernel
from husp.phantom.bmode import BModeParams
from husp.scanner import psf, synthesis
from husp.scanner.state import ConsoleSettings

pytestmark = pytest.mark.skipif(not kernel.available(), reason="render kernels not built")

TOLERANCE = 2e-5
PARAMS = BModeParams(frequency_mhz=12.0, focus_mm=12.0, depth_of_field_mm=10.0, seed=11,
                     psf_axial_fwhm_mm=0.22, psf_lateral_fwhm_mm=1.0)  # fmt: skip


def field_of(h: int, w: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    f = rng.standard_normal((h, w)) + 1j * rng.standard_normal((h, w))
    f[h // 3, w // 2] += 40.0  # a point echo: the kernel's shape shows whole
    f[:, :3] *= 5.0  # a bright edge column: the mirrored ends
    return f.astype(np.complex64)


def case_of(mm_per_px: float, console: ConsoleSettings, h: int = 240, w: int = 300):
    depths = np.arange(h) * mm_per_px
    beam = synthesis.beam_of(PARAMS, console, 30.0, depths[-1], 0.2)
    return depths, beam, field_of(h, w, 1), field_of(h, w, 2)


#: (mm per pixel, console): display pixels, finer (zoomed: wide kernels), coarser (a deep
#: view: rows under GAUSS_SIGMA_PX, integrated from their cut spectrum), another focus
CASES = [
    (0.063, ConsoleSettings()),
    (0.0315, ConsoleSettings(focus_mm=6.0)),
    (0.25, ConsoleSettings(frequency_mhz=15.0)),
    (0.126, ConsoleSettings(frequency_mhz=6.0, focus_mm=20.0)),
]


@pytest.mark.parametrize("lateral", ["sums", "fft"])
@pytest.mark.parametrize(("mm_per_px", "console"), CASES)
def test_the_compiled_psf_is_the_references(monkeypatch, lateral, mm_per_px, console):
    monkeypatch.setattr(psf, "LATERAL_FFT_TAPS", 10**9 if lateral == "sums" else 0)
    depths, beam, field, noise = case_of(mm_per_px, console)
    ref = synthesis.point_spread(field, depths, beam, noise, engine="reference")
    fast = synthesis.point_spread(field, depths, beam, noise, engine="fast")
    rms = float(np.sqrt(np.mean(np.abs(ref) ** 2)))
    assert fast.dtype == np.complex64 and fast.shape == ref.shape
    assert np.abs(fast - ref).max() <= TOLERANCE * rms
    # the noise term alone, which a kept field takes each frame (Scanner.form)
    n_ref = synthesis.noise_spread(noise, depths, beam, engine="reference")
    n_fast = synthesis.noise_spread(noise, depths, beam, engine="fast")
    assert np.abs(n_fast - n_ref).max() <= TOLERANCE * float(np.sqrt(np.mean(np.abs(n_ref) ** 2)))


def test_some_rows_have_narrow_kernels_in_the_coarse_case():
    """The coarse case reaches the integrated taps (rows under GAUSS_SIGMA_PX), the fine
    one the widest kernels: both ways of making taps are under test."""
    for mm_per_px, console, want in ((0.25, CASES[2][1], "narrow"), (0.0315, CASES[1][1], "wide")):
        depths, beam, _, _ = case_of(mm_per_px, console)
        _, sig = synthesis.sigmas_px(beam, depths, mm_per_px)
        if want == "narrow":
            assert sig.min() < psf.GAUSS_SIGMA_PX
        else:
            assert sig.max() > 4 * psf.GAUSS_SIGMA_PX


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_the_psf_is_the_echoes_plus_the_noises(engine):
    """point_spread(field, noise) = point_spread(field) + noise_spread(noise): what lets the
    scanner keep the field and add each frame's noise."""
    depths, beam, field, noise = case_of(0.063, ConsoleSettings())
    both = synthesis.point_spread(field, depths, beam, noise, engine=engine)
    apart = synthesis.point_spread(field, depths, beam, None, engine=engine)
    apart = apart + synthesis.noise_spread(noise, depths, beam, engine=engine)
    rms = float(np.sqrt(np.mean(np.abs(both) ** 2)))
    assert np.abs(both - apart).max() <= TOLERANCE * rms


def test_a_padding_wider_than_the_image_takes_the_reference():
    """The reference wraps a row whose padding is longer than it: the compiled path hands
    such an image (a few columns) to the reference, so the two are equal."""
    depths, beam, field, noise = case_of(0.063, ConsoleSettings(), h=40, w=12)
    ref = synthesis.point_spread(field, depths, beam, noise, engine="reference")
    assert np.array_equal(synthesis.point_spread(field, depths, beam, noise, engine="fast"), ref)


def test_the_kernels_refuse_bad_arguments():
    img = np.zeros((4, 5), np.complex64)
    with pytest.raises(ValueError, match="lateral"):  # a period too short for pad + row
        kernel.psf_lateral(img, np.ones((4, 3), np.float32), np.full(4, 2, np.int32), 3, 7)
    with pytest.raises(ValueError, match="lateral"):  # a negative radius
        kernel.psf_lateral(img, np.ones((4, 3), np.float32), np.full(4, -1, np.int32), 2, 9)


@pytest.mark.parametrize("sigma", [4.0, 7.0, 10.8, 21.6])  # by the sums twice, by FFT twice
@pytest.mark.parametrize("width", [604, 61])  # a row narrower than the FFT's kernel too
def test_the_row_gaussian_is_scipys_either_way(sigma, width):
    """psf.rows_gaussian (the muscle's correlation along the rows): scipy's
    gaussian_filter1d with mode "reflect" to float rounding, by the compiled sums up to
    ROW_FFT_RADIUS and by FFT beyond, in bands of rows."""
    from scipy import ndimage

    from husp.scanner.psf import ROW_FFT_RADIUS, axial_taps, rows_gaussian

    rng = np.random.default_rng(int(sigma * 10) + width)
    x = rng.standard_normal((130, width)) + 1j * rng.standard_normal((130, width))
    x = x.astype(np.complex64)
    half = axial_taps(sigma)
    assert (len(half) - 1 > ROW_FFT_RADIUS) == (sigma > 10.0)
    got = rows_gaussian(x, half)
    ref = ndimage.gaussian_filter1d(x.real.astype(np.float64), sigma, axis=1, mode="reflect")
    ref = ref + 1j * ndimage.gaussian_filter1d(x.imag.astype(np.float64), sigma, axis=1,
                                               mode="reflect")  # fmt: skip
    rms = float(np.sqrt(np.mean(np.abs(ref) ** 2)))
    assert got.shape == x.shape and got.dtype == np.complex64
    assert np.abs(got - ref).max() <= 1e-5 * rms
