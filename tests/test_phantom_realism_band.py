"""The bundled phantom against the real scan BoneUltrasound_L14 (docs/phantom.md §8): a
seeded synthesis of the wrist region's forearm short-axis view (the region's own anatomy
and B-mode presets, on a slab around the target's plane) keeps its tissues' figures within
20 % of the real scan's; and the synthesis is reproducible, byte for byte."""

import dataclasses

import numpy as np
import pytest

from husp.cases.importers.sequence_file import read_sequence_file
from husp.phantom import bmode, library, realism

PLUS = ("data", "plus", "TestImages", "BoneUltrasound_L14.igs.mha")
REAL_MM_PER_PX = 0.0854  # BoneUltrasound_L14_config.xml, Image -> Probe
Y_MM, X_MM, DEPTH_MM = 25.0, (9.0, 47.0), 30.0  # wrist: median-nerve-forearm-sax
DISPLAY_MM_PER_PX = 38.0 / 600

#: (tissue, figure): the figures that lie in the band (docs/phantom.md §8 lists the others)
IN_BAND = [
    ("muscle", "mean"),
    ("muscle", "median"),
    ("muscle", "mean/SD"),
    ("muscle", "ACF axial mm"),
    ("bone surface", "mean"),
    ("bone surface", "mean/SD"),
    ("shadow", "mean"),
]


@pytest.fixture(scope="module")
def wrist():
    region = library.REGIONS["wrist"]
    return region.phantom(region.spacing_mm), region.bmode


def _synthesise(phantom, params, half_mm=4.0):
    slab = realism.phantom_slab(phantom, Y_MM, half_mm)
    return slab, bmode.synthesise(slab, params).bmode


def test_wrist_forearm_lies_in_the_band_of_the_real_scan(shared, wrist):
    seq = read_sequence_file(shared(*PLUS))
    real = realism.tissue_stats(
        [realism.real_masks(seq.pixels[f], REAL_MM_PER_PX) for f in (5, 10, 15)]
    )
    phantom, params = wrist
    slab, vol = _synthesise(phantom, params)
    img, lab = realism.slab_image(slab, vol, X_MM, DEPTH_MM, DISPLAY_MM_PER_PX)
    kinds = {s.label: s.kind for s in slab.structures}
    ph = realism.tissue_stats([realism.phantom_masks(img, lab, kinds, DISPLAY_MM_PER_PX)])
    out = []
    for tissue, fig in IN_BAND:
        r, p = real[tissue].figures()[fig], ph[tissue].figures()[fig]
        d = realism.relative_difference(p, r)
        if not abs(d) <= 0.2:
            out.append(f"{tissue} {fig}: phantom {p:.2f} vs real {r:.2f} ({d:+.0%})")
    assert not out, "outside the 20 % band: " + "; ".join(out)
    # the histogram distance stays at the level measured after the tuning (before: 21.5)
    assert realism.emd_grey(real["muscle"].histogram, ph["muscle"].histogram) < 10.0


def test_synthesis_is_reproducible_by_seed(wrist):
    phantom, params = wrist
    _, a = _synthesise(phantom, params, half_mm=1.0)
    _, b = _synthesise(phantom, params, half_mm=1.0)
    assert a.tobytes() == b.tobytes()
    _, c = _synthesise(phantom, dataclasses.replace(params, seed=params.seed + 1), half_mm=1.0)
    assert not np.array_equal(a, c)


def test_bundled_cases_render_at_display_resolution():
    """At least 600 px across the probe (docs/phantom.md §3), not the voxel grid."""
    for name, region in library.REGIONS.items():
        p = region.probe
        assert p["width_mm"] / p["mm_per_px"] >= 600, name
        assert p["mm_per_px"] < region.spacing_mm, name
