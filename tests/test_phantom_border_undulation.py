"""The muscles' borders' undulation (husp/phantom/border_undulation.py), off in the bundled
build and tried at TRIED_SD_MM: the label volume's muscle, fat and background borders are
displaced in depth by a seeded smooth field, every other structure keeps its analytic
outline, and the shoulder's deltoid border, one level line across the image, is tilted
along its course as the real scan's fascia streaks are (docs/phantom.md §8, the tenth
tuning)."""

import dataclasses
import functools
import runpy
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from husp.phantom import anatomy, bmode, border_undulation, library, realism

FASCIA_SPLIT = runpy.run_path(
    str(Path(__file__).resolve().parents[1] / "bench" / "fascia_split.py")
)


TRIED = border_undulation.TRIED_SD_MM


@functools.cache
def _bundled():
    region = library.REGIONS["shoulder"]
    return region, region.phantom(region.spacing_mm)


def _analytic(ph):
    """The same structures rasterised without the undulation (rasterise numbers them as the
    phantom's own labels)."""
    return anatomy.rasterise(ph.grid, list(ph.structures))


@functools.cache
def _shoulder():
    """The bundled shoulder with its borders undulated at the tried amplitude."""
    region, ph = _bundled()
    kinds = [s.kind for s in ph.structures]
    moving = np.zeros(256, bool)
    moving[0] = True
    moving[1 : len(kinds) + 1] = [k in border_undulation.MOVING_KINDS for k in kinds]
    bone = np.isin(ph.labels, [s.label for s in ph.structures if s.kind == "bone"])
    seed = border_undulation.seed_of(ph.region)
    moved = border_undulation.undulate(ph.labels, ph.grid, moving, seed, bone, sd_mm=TRIED)
    border_undulation.inside_own_boxes(moved, ph.labels, ph.grid, ph.structures)
    return region, dataclasses.replace(ph, labels=moved)


def test_the_bundled_build_is_the_analytic_shapes():
    """Off (UNDULATION_SD_MM = 0): the bundled phantoms' labels bit for bit as rasterised."""
    _, ph = _bundled()
    assert border_undulation.UNDULATION_SD_MM == 0.0
    assert (ph.labels == _analytic(ph)).all()


def test_only_muscle_fat_and_background_move_and_their_volumes_hold():
    _, ph = _shoulder()
    before = _analytic(ph)
    moving = {s.label for s in ph.structures if s.kind in border_undulation.MOVING_KINDS} | {0}
    changed = before != ph.labels
    assert changed.sum() > 1000  # the borders did move
    assert np.isin(before[changed], list(moving)).all()
    assert np.isin(ph.labels[changed], list(moving)).all()
    for st in ph.structures:
        n0, n1 = int((before == st.label).sum()), int((ph.labels == st.label).sum())
        if st.kind in border_undulation.MOVING_KINDS:
            assert abs(n1 - n0) <= 0.02 * n0 + 50, st.name
        else:
            assert n1 == n0, st.name


def test_the_skin_layers_stay_flat_and_the_field_is_seeded():
    region, ph = _shoulder()
    before = _analytic(ph)
    top = int(border_undulation.UNDULATION_FROM_MM / ph.grid.spacing_mm)
    assert (before[:, :, :top] == ph.labels[:, :, :top]).all()
    seed = border_undulation.seed_of(ph.region)
    other = border_undulation.displacement_mm(ph.grid, seed + 1, TRIED)
    mine = border_undulation.displacement_mm(ph.grid, seed, TRIED)
    assert (mine == border_undulation.displacement_mm(ph.grid, seed, TRIED)).all()
    assert not np.allclose(other, mine)
    deep = mine[:, :, top + int(2.0 / ph.grid.spacing_mm) :]
    assert deep.std() == pytest.approx(TRIED, rel=0.05)


def test_the_deltoid_top_border_is_no_level_line():
    """Down each column at the band slab's plane, the deltoid's first voxel: about its own
    5 mm running mean it wanders by 0.13 mm RMS across the 38 mm image (before: 0.06, the
    voxel steps of its gentle 20 mm wave)."""
    _, ph = _shoulder()
    region_name, y_mm, x_mm, _ = realism.BAND_SLABS["shoulder SAX"]
    g = ph.grid
    j = int(round((y_mm - g.origin_mm[1]) / g.spacing_mm))
    cols = g.index_range(0, x_mm - 19.0, x_mm + 19.0)
    deltoid = ph.structure("deltoid").label
    for labels, lo, hi in ((_analytic(ph), 0.0, 0.08), (ph.labels, 0.10, 0.6)):
        m = labels[cols, j, :] == deltoid
        has = m.any(axis=1)
        top = np.argmax(m, axis=1)[has] * g.spacing_mm
        # the border's course about its own 5 mm running mean (the Layer's own gentle wave,
        # 20 mm long, is in that mean; what is left is the border's course within a streak)
        run = ndimage.uniform_filter1d(top, int(round(5.0 / g.spacing_mm)), mode="nearest")
        rms = float(np.std(top - run))
        assert lo <= rms <= hi, rms


def test_the_shoulder_slabs_fascia_streaks_are_tilted_along_their_course():
    """The shoulder band slab's fascia (the deltoid's borders), undulated: the tilts of its
    streaks' 5 mm pieces spread as the real scan's (SD 9.6 deg, |median| 7.3; here 7.0 and
    3.3); the bundled analytic level border reads SD 3.7 deg, |median| 1.7."""
    region, ph = _shoulder()
    _, y_mm, x_mm, depth_mm = realism.BAND_SLABS["shoulder SAX"]
    slab = realism.phantom_slab(ph, y_mm, 4.0)
    vol = bmode.synthesise(slab, region.bmode).bmode
    mm = realism.BAND_MM_PER_PX
    img, lab = realism.slab_image(slab, vol, (x_mm - 19.0, x_mm + 19.0), depth_mm, mm)
    kinds = {s.label: s.kind for s in slab.structures}
    fascia = realism.phantom_masks(img, lab, kinds, mm).masks["fascia"]
    _, tilts = FASCIA_SPLIT["streak_tilts"](fascia, mm)
    assert len(tilts) >= 8
    assert tilts.std() >= 5.5, tilts
    assert np.median(np.abs(tilts)) >= 2.5, tilts
