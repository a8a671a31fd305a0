"""Reconstruction vs PLUS's own result, analytic reconstructions, hole filling, export."""

import numpy as np
import pytest
import SimpleITK as sitk

from husp.cases import Frames, Volume
from husp.cases.importers.plus_config import HoleFillingElement
from husp.cases.importers.plus_sequence import import_plus_sequence
from husp.cases.reconstruct import ReconstructionOptions, compare_volumes, fill_holes, reconstruct
from husp.cases.volume import read_volume, write_volume
from husp.rotations import euler_zyx_to_matrix

PLUS = ("data", "plus")


@pytest.fixture(scope="module")
def spine(request):
    from tests.conftest import require_shared

    seq = require_shared(*PLUS, "TestImages", "SpinePhantomFreehand.igs.mha")
    cfg = require_shared(
        *PLUS, "ConfigFiles", "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml"
    )
    ref = require_shared(*PLUS, "TestImages", "vtkVolumeReconstructorTestNNMEANvolumeRef.mha")
    frames, _, _, config = import_plus_sequence(seq, cfg, progress=False)
    opts = ReconstructionOptions.from_plus(config.reconstruction)
    return reconstruct(frames, opts, progress=False), read_volume(ref), frames


def test_spine_phantom_matches_plus_reference(spine):
    """Figures measured: origin equal to 0.0004 mm, 148x107x105 vs PLUS's 147x106x105
    (PLUS's current source rounds the extent up; its reference is one voxel smaller in x
    and y), correlation 0.9995, mean |difference| 0.50 grey levels, 77% identical."""
    rec, ref, _ = spine
    cmp = compare_volumes(rec.volume, rec.filled, ref)
    assert cmp.origin_difference_mm < 0.01
    assert all(abs(a - b) <= 1 for a, b in zip(cmp.size_ours, cmp.size_reference, strict=True))
    assert cmp.voxels_compared > 400_000
    assert cmp.correlation > 0.998
    assert cmp.mean_abs_difference < 1.0
    assert cmp.identical_fraction > 0.7


def test_reslice_at_a_recorded_plane_gives_back_the_frame(spine):
    from husp.cases.reslice import reslice

    rec, _, frames = spine
    img = reslice(rec.volume, frames.image_to_recording[10], frames.width, frames.height)
    f = frames.pixels[10].astype(float)
    m = (img > 0) | (f > 0)
    assert m.sum() > 100_000 and np.corrcoef(img[m].astype(float), f[m])[0, 1] > 0.95  # 0.983


def _sweep_frames(f, n=40, w=48, h=40, s=0.25, tilt_deg=0.0):
    """Frames of the analytic field f(p) (p in mm) from a sweep along x."""
    mats, pix = [], []
    rot = euler_zyx_to_matrix(0.0, tilt_deg, 0.0)
    for k in range(n):
        m = np.eye(4)
        m[:3, 0] = rot @ [0, s, 0]
        m[:3, 1] = rot @ [0, 0, s]
        m[:3, 2] = 0
        m[:3, 3] = [0.2 * k, -0.5 * (w - 1) * s, 0]
        vv, uu = np.mgrid[0:h, 0:w]
        p = (m @ np.stack([uu.ravel(), vv.ravel(), 0 * uu.ravel(), 1 + 0 * uu.ravel()]))[:3]
        pix.append(np.clip(np.round(f(p)), 0, 255).reshape(h, w).astype(np.uint8))
        mats.append(m)
    return Frames(np.stack(pix), np.stack(mats))


@pytest.mark.parametrize("interpolation", ["nearest", "linear"])
def test_reconstructs_an_analytic_field(interpolation):
    def f(p):
        return 20 + 8 * p[0] + 10 * p[1] + 15 * p[2]  # grey levels, p in mm

    frames = _sweep_frames(f, tilt_deg=10.0)
    opts = ReconstructionOptions(spacing_mm=(0.5, 0.5, 0.5), interpolation=interpolation)
    opts.fill_holes = False
    rec = reconstruct(frames, opts, progress=False)
    ijk = np.argwhere(rec.weight > (0.5 if interpolation == "linear" else 0))
    p = rec.volume.origin + ijk * 0.5
    truth = np.clip(f(p.T), 0, 255)
    got = rec.volume.data[tuple(ijk.T)].astype(float)
    inner = (truth > 5) & (truth < 250)
    err = np.abs(got - truth)[inner]
    # NN puts pixels up to half a voxel (0.25 mm/axis) from the voxel centre
    assert inner.sum() > 1000 and np.mean(err) < 3.0 and np.percentile(err, 99) < 8.0


def test_stick_hole_filling_follows_plus():
    grey = np.zeros((9, 5, 5), np.uint8)
    hit = np.zeros(grey.shape, bool)
    grey[0, 2, 2], grey[4, 2, 2] = 100, 200  # holes between along x, 3 voxels
    hit[0, 2, 2] = hit[4, 2, 2] = True
    out, filled = fill_holes(grey, hit, hit.astype(np.float32), [HoleFillingElement("STICK")])
    # PLUS's weights: w_fwd = (rvs + 1) / (fwd + rvs + 1), value truncated
    assert list(out[:5, 2, 2]) == [100, 140, 160, 180, 200]
    assert filled[1:4, 2, 2].all() and not filled[6, 2, 2]
    short = [HoleFillingElement("STICK", stick_length_limit=4)]
    _, filled = fill_holes(grey, hit, hit.astype(np.float32), short)
    assert not filled[2, 2, 2]  # the stick spans 5 voxels > limit 4


@pytest.mark.parametrize("suffix", [".nrrd", ".mha"])
def test_export_reads_back_in_simpleitk(tmp_path, suffix):
    rng = np.random.default_rng(1)
    data = rng.integers(0, 255, (7, 5, 4), dtype=np.uint8)
    direction = euler_zyx_to_matrix(10.0, -20.0, 30.0)
    vol = Volume(data, [12.5, -3.0, 40.25], [0.5, 0.75, 1.25], direction)
    path = tmp_path / f"v{suffix}"
    write_volume(path, vol)
    img = sitk.ReadImage(str(path))
    np.testing.assert_allclose(img.GetOrigin(), vol.origin, atol=1e-6)
    np.testing.assert_allclose(img.GetSpacing(), vol.spacing, atol=1e-6)
    np.testing.assert_allclose(np.reshape(img.GetDirection(), (3, 3)), direction, atol=1e-6)
    arr = sitk.GetArrayFromImage(img)  # (z, y, x)
    np.testing.assert_array_equal(arr.transpose(2, 1, 0), data)
    p = img.TransformIndexToPhysicalPoint((3, 2, 1))
    np.testing.assert_allclose(p, (vol.index_to_recording() @ [3, 2, 1, 1])[:3], atol=1e-6)
    back = read_volume(path)
    np.testing.assert_array_equal(back.data, data)
    np.testing.assert_allclose(back.directions, direction, atol=1e-9)


def test_reconstruct_command_writes_a_volume(tmp_path, capsys):
    from husp.cases import save_case
    from husp.cli import main
    from tests.cases_fixtures import tiny_case

    save_case(tiny_case(), tmp_path / "c")
    out = tmp_path / "v.mha"
    assert (
        main(["reconstruct", str(tmp_path / "c"), "--spacing", "1", "--out", str(out), "--quiet"])
        == 0
    )
    assert "frames ->" in capsys.readouterr().out
    img = sitk.ReadImage(str(out))
    assert img.GetSpacing() == (1.0, 1.0, 1.0)
    np.testing.assert_allclose(img.GetOrigin(), [0.0, -7.25, 0.0], atol=1e-6)
    roi = ["--roi", "1", "-2", "0", "5", "2", "4", "--clip", "0", "0", "10", "20"]
    assert (
        main(
            [
                "reconstruct",
                str(tmp_path / "c"),
                "--spacing",
                "1",
                "--out",
                str(out),
                *roi,
                "--quiet",
            ]
        )
        == 0
    )
    img = sitk.ReadImage(str(out))
    assert img.GetSize() == (5, 5, 5) and img.GetOrigin() == (1.0, -2.0, 0.0)
    # the clip keeps columns 0..10 (y -7.25..-2.25 mm): nothing reaches y > -2.25
    arr = sitk.GetArrayFromImage(img)  # (z, y, x)
    assert arr[:, 1:, :].max() == 0 and arr[:, 0, :].max() > 0
