"""The interfaces' coherent echo through the PSF's axial pass of its own
(husp.scanner.synthesis.point_spread's `coherent`, docs/image-engine.md §2d "The echo
sampled in power"): a sheet one pixel thick comes out at the beam's own axial width, not
the one widened by the grid's term (GRID_FWHM_VOXELS) that the echoes take, with the same
lateral spread and unit energy at its own width; the compiled passes give the reference's."""

import math

import numpy as np
import pytest

from husp.cases import kernel
from husp.phantom.bmode import BModeParams
from husp.scanner import synthesis
from husp.scanner.state import ConsoleSettings

H, W, MM_PX, VOXEL_MM = 160, 240, 0.063, 0.2


def beam_and_depths():
    params = BModeParams()
    depths = np.arange(H) * MM_PX
    beam = synthesis.beam_of(params, ConsoleSettings(), depths[-1], depths[-1], VOXEL_MM)
    return beam, depths


def sheet() -> np.ndarray:
    f = np.zeros((H, W), np.complex64)
    f[H // 2, :] = 1.0
    return f


def axial_fwhm_px(image: np.ndarray) -> float:
    col = np.abs(image[:, W // 2]).astype(np.float64)
    above = np.nonzero(col >= col.max() / 2)[0]
    return float(above[-1] - above[0] + 1)


ENGINES = ["reference"] + (["fast"] if kernel.available() else [])


@pytest.mark.parametrize("engine", ENGINES)
def test_a_coherent_sheet_keeps_the_beams_own_axial_width(engine):
    beam, depths = beam_and_depths()
    assert beam.coherent_axial_fwhm_mm < beam.axial_fwhm_mm  # the grid's term is left out
    zero = np.zeros((H, W), np.complex64)
    apart = synthesis.point_spread(zero, depths, beam, None, engine, sheet())
    inside = synthesis.point_spread(sheet(), depths, beam, None, engine)
    own = beam.coherent_axial_fwhm_mm / MM_PX
    widened = beam.axial_fwhm_mm / MM_PX
    print(axial_fwhm_px(apart), own, axial_fwhm_px(inside), widened)
    assert abs(axial_fwhm_px(apart) - own) <= 1.5
    assert abs(axial_fwhm_px(inside) - widened) <= 1.5
    assert axial_fwhm_px(inside) - axial_fwhm_px(apart) >= 2  # the test tells them apart
    # energy-normalised at its own width: the column's energy ratio is the amplitude
    # ratio of the two normalisations, sqrt(own / widened) squared
    e_apart = (np.abs(apart[:, W // 2]) ** 2).sum()
    e_inside = (np.abs(inside[:, W // 2]) ** 2).sum()
    assert e_apart / e_inside == pytest.approx(1.0, rel=0.02)
    peak_ratio = np.abs(apart[H // 2, W // 2]) / np.abs(inside[H // 2, W // 2])
    assert peak_ratio == pytest.approx(math.sqrt(widened / own), rel=0.05)


@pytest.mark.skipif(not kernel.available(), reason="render kernels not built")
@pytest.mark.parametrize("w", [W, W + 1])  # a real field's pass as a complex image half as wide
def test_the_compiled_coherent_pass_is_the_references(w):
    beam, depths = beam_and_depths()
    rng = np.random.default_rng(3)
    field = (rng.normal(size=(H, w)) + 1j * rng.normal(size=(H, w))).astype(np.complex64)
    coherent = np.where(rng.random((H, w)) < 0.05, rng.random((H, w)), 0).astype(np.float32)
    fast = synthesis.point_spread(field, depths, beam, None, "fast", coherent)
    ref = synthesis.point_spread(field, depths, beam, None, "reference", coherent)
    rms = np.sqrt(np.mean(np.abs(ref) ** 2))
    assert np.abs(fast - ref).max() < 2e-5 * rms * 10
    without = synthesis.point_spread(field, depths, beam, None, "fast")
    assert np.abs(fast - without).max() > 1e-2 * rms  # the coherent part is there
