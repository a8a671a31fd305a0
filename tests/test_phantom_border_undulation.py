"""The muscles' borders' undulation (husp/phantom/border_undulation.py), on in the bundled
build at UNDULATION_SD_MM: the label volume's muscle, fat and background borders are
displaced in depth by a seeded smooth field, every other structure keeps its analytic
outline, and the shoulder's deltoid border, one level line across the image, is tilted
along its course as the real scan's fascia streaks are; every random field of the echo
model is drawn independent of where the labels lie, so a moved border changes the echo at
that border alone (docs/phantom.md §3, §8 the tenth and eleventh tunings)."""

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


SD = border_undulation.UNDULATION_SD_MM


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
    """The bundled shoulder, its borders undulated (the build's own labels)."""
    return _bundled()


def test_the_bundled_build_undulates_its_muscles_borders():
    """On (UNDULATION_SD_MM > 0): the bundled phantom's labels are the analytic shapes with
    the muscles' borders moved, and building it again gives the same labels (seeded)."""
    region, ph = _bundled()
    assert border_undulation.UNDULATION_SD_MM > 0.0
    assert (ph.labels != _analytic(ph)).sum() > 1000
    assert (region.phantom(region.spacing_mm).labels == ph.labels).all()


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
    other = border_undulation.displacement_mm(ph.grid, seed + 1, SD)
    mine = border_undulation.displacement_mm(ph.grid, seed, SD)
    assert (mine == border_undulation.displacement_mm(ph.grid, seed, SD)).all()
    assert not np.allclose(other, mine)
    deep = mine[:, :, top + int(2.0 / ph.grid.spacing_mm) :]
    assert deep.std() == pytest.approx(SD, rel=0.05)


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
    streaks' 5 mm pieces spread as the real scan's (SD 9.6 deg, |median| 7.3; here 7.5 and
    4.6); the analytic level border reads SD 6.8 deg, |median| 1.9 (3.7 and 1.7 on main's
    draw)."""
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


@functools.cache
def _shoulder_slab():
    """The shoulder band slab with the analytic shapes (no undulation) and the same slab as
    the build undulates it."""
    region, ph = _bundled()
    _, y_mm, _, _ = realism.BAND_SLABS["shoulder SAX"]
    analytic = dataclasses.replace(ph, labels=_analytic(ph))
    return region, realism.phantom_slab(analytic, y_mm, 4.0), realism.phantom_slab(ph, y_mm, 4.0)


def _raised_muscle_top():
    """The analytic slab with the muscles' topmost border raised by one voxel in one column:
    the voxel above the topmost muscle voxel (fat or the background) turned muscle."""
    _, slab, _ = _shoulder_slab()
    kinds = np.array(["connective"] + [s.kind for s in slab.structures])
    muscle = kinds[slab.labels] == "muscle"
    i, j, k = np.argwhere(muscle)[np.argmin(np.nonzero(muscle)[2])]
    labels = slab.labels.copy()
    assert kinds[labels[i, j, k - 1]] in border_undulation.MOVING_KINDS + ("connective",)
    labels[i, j, k - 1] = labels[i, j, k]
    return dataclasses.replace(slab, labels=labels)


def _undulated():
    """The slab as the build undulates it."""
    return _shoulder_slab()[2]


#: how far a moved voxel reaches into the scattering field (mm): the epimysium's outline
#: is smoothed over EPIMYSIUM_NORMAL_MM (a Gaussian cut at 4 SD) and the sheath is
#: EPIMYSIUM_MM thick; the muscle's lateral correlation is drawn over the grid, not the
#: muscle's voxels, so it does not reach at all
REACH_MM = 4 * bmode.EPIMYSIUM_NORMAL_MM + bmode.EPIMYSIUM_MM + 0.4


@pytest.mark.parametrize("move", [_raised_muscle_top, _undulated], ids=["one voxel", "undulated"])
def test_a_moved_border_changes_the_scatterers_at_that_border_alone(move):
    """Every random field of the echo model is drawn independent of where the labels lie:
    with one border moved (one voxel; or every muscle/fat border, undulated), the
    scattering field (the diffuse speckle and every texture) farther than REACH_MM from a
    changed voxel is bit for bit as before (drawn over the muscles' bounding box from the
    shared generator, and the fat's and vessel walls' phases by their voxels' count, a
    moved border redrew every muscle's speckle and every later texture)."""
    region, slab, _ = _shoulder_slab()
    moved = move()
    changed = moved.labels != slab.labels
    assert changed.any()
    r = int(np.ceil(REACH_MM / slab.grid.spacing_mm))
    far = ~ndimage.binary_dilation(changed, np.ones((2 * r + 1,) * 3, bool))
    before = bmode.scattering_field(slab, region.bmode)
    after = bmode.scattering_field(moved, region.bmode)
    assert far.sum() > 0.3 * far.size
    assert (before[far] == after[far]).all()
    assert not (before[changed] == after[changed]).all()


def test_a_border_moved_by_one_voxel_changes_the_image_in_its_own_columns_alone():
    """The built B-mode volume with the muscles' topmost border raised by one voxel: beyond
    3 mm across the beam from that voxel (the beam's lateral reach, its Gaussian cut at 4
    SD of a 1-2 mm FWHM) every voxel is bit for bit as before; in its own columns the path
    below it changes (muscle's attenuation, not fat's). Drawn over the muscles' bounding
    box, the one voxel redrew the whole image's muscle."""
    region, slab, _ = _shoulder_slab()
    moved = _raised_muscle_top()
    (i, j, _), *_ = np.argwhere(moved.labels != slab.labels)
    before = bmode.synthesise(slab, region.bmode).bmode
    after = bmode.synthesise(moved, region.bmode).bmode
    r = int(np.ceil(3.0 / slab.grid.spacing_mm))
    far = np.ones(slab.grid.shape[:2], bool)
    far[max(0, i - r) : i + r + 1, max(0, j - r) : j + r + 1] = False
    assert far.sum() > 0.5 * far.size
    assert (before[far] == after[far]).all()
    assert (before != after).any()
