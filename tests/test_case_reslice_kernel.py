"""The compiled per-frame kernels (firmware/render/, husp.cases.kernel) give the reference's
images: scipy.ndimage's reslice and numpy's anisotropy, on seeded data (docs/image-engine.md
§2b states the tolerance: identical but for a rounding tie now and then)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from husp.cases import Fibres, ProbePose, Volume
from husp.cases import kernel as kn
from husp.cases.anisotropy import Anisotropy
from husp.cases.engine import ImageEngine
from husp.cases.reslice import reslice
from husp.rotations import euler_zyx_to_matrix
from tests.cases_fixtures import tendon_case

pytestmark = pytest.mark.skipif(
    not kn.available(), reason=f"render kernels not built ({kn.library_path()}): make firmware"
)


def random_plane(rng, centre, mm_per_px, width, height):
    """An oblique image plane (T_R<-image) of width x height pixels through `centre`."""
    r = euler_zyx_to_matrix(*rng.uniform(-180, 180, 3))
    m = np.eye(4)
    m[:3, 0], m[:3, 1] = r[:, 0] * mm_per_px, r[:, 1] * mm_per_px
    m[:3, 2] = r[:, 2]
    m[:3, 3] = centre - m[:3, 0] * rng.uniform(0.3, 0.7) * width
    m[:3, 3] -= m[:3, 1] * rng.uniform(0.3, 0.7) * height
    return m


def volume(rng, shape, dtype, spacing=(0.4, 0.3, 0.25)):
    data = rng.integers(0, np.iinfo(dtype).max, shape, endpoint=True).astype(dtype)
    return Volume(data, [-3.0, 2.0, 1.0], list(spacing), np.eye(3))


@pytest.mark.parametrize("order", [0, 1])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_kernel_reslice_matches_scipy_on_oblique_planes(order, dtype):
    rng = np.random.default_rng(11)
    vol = volume(rng, (70, 60, 50), dtype)
    centre = vol.origin + 0.5 * np.array(vol.shape) * vol.spacing
    differing = total = 0
    for _ in range(12):
        plane = random_plane(rng, centre, 0.1, 300, 240)
        fast = reslice(vol, plane, 300, 240, order=order, fill=7, engine="fast")
        ref = reslice(vol, plane, 300, 240, order=order, fill=7, engine="reference")
        assert fast.dtype == ref.dtype == dtype and fast.shape == ref.shape == (240, 300)
        diff = np.abs(fast.astype(np.int64) - ref.astype(np.int64))
        # a trilinear sample that falls on a half grey level may round either way
        assert diff.max() <= (1 if order == 1 else 0)
        differing += int((diff > 0).sum())
        total += diff.size
        assert (ref == 7).any() and (ref != 7).mean() > 0.1  # partly inside, partly out
    assert differing / total < 1e-4


def test_kernel_reslice_walks_either_axis_and_any_strides():
    rng = np.random.default_rng(12)
    base = volume(rng, (40, 50, 30), np.uint8)
    # a transposed (non-contiguous) view of the same voxels, and planes whose depth runs
    # along each volume axis (so the kernel walks columns in some, rows in others)
    data_t = np.asarray(base.data).transpose(2, 0, 1)
    vol_t = Volume(data_t, [0.0, 0.0, 0.0], [0.25, 0.3, 0.4], np.eye(3))
    for vol in (base, vol_t):
        for axes in ((0, 1), (1, 0), (2, 0), (1, 2)):
            plane = np.eye(4)
            plane[:3, :3] = 0
            plane[axes[0], 0], plane[axes[1], 1] = 0.07, 0.09
            plane[:3, 2] = np.cross(plane[:3, 0], plane[:3, 1]) / (0.07 * 0.09)
            plane[:3, 3] = [0.3, 0.2, 0.5]
            for order in (0, 1):
                fast = reslice(vol, plane, 90, 110, order=order, engine="fast")
                ref = reslice(vol, plane, 90, 110, order=order, engine="reference")
                assert np.abs(fast.astype(int) - ref.astype(int)).max() <= order


def test_engine_renders_the_reference_image_with_anisotropy():
    case = tendon_case()
    fast = ImageEngine(case, kernels="fast")
    ref = ImageEngine(case, kernels="reference")
    assert fast.anisotropy is not None
    rng = np.random.default_rng(13)
    darkened = 0
    for _ in range(25):
        pose = ProbePose(*rng.uniform(-2, 2, 2), *rng.uniform(-15, 15, 2), rng.uniform(0, 180))
        a, b = fast.render(pose), ref.render(pose)
        assert np.array_equal(a.pixels, b.pixels)
        la = fast.label_image(a.image_to_recording, a.pixels.shape[1], a.pixels.shape[0])
        lb = ref.label_image(b.image_to_recording, b.pixels.shape[1], b.pixels.shape[0])
        assert np.array_equal(la, lb)
        plain = reslice(case.volume, a.image_to_recording, fast.width_px, fast.height_px)
        darkened += int((a.pixels < plain.astype(int) - 5).sum())
    assert darkened > 1000  # the poses really tilted the tendon off perpendicular


def test_kernel_anisotropy_matches_numpy_on_a_random_fibre_field():
    """Fibres in every direction on a grid of its own (not the label grid: each pixel then
    keeps its image label), labels over the lobe table's range."""
    rng = np.random.default_rng(14)
    case = tendon_case()
    shape = (30, 20, 20)
    d = rng.integers(-127, 128, shape + (3,)).astype(np.int8)
    d[rng.random(shape) < 0.1] = 0  # some voxels without a fibre
    m = np.eye(4)
    m[:3, :3] *= 0.5
    m[:3, 3] = [-7.0, -5.0, 0.0]
    an = Anisotropy(case.structures, Fibres(d, m, 60.0), labels=case.labels)
    assert an.labels is None  # a grid of its own
    lab = rng.integers(0, 6, (80, 90)).astype(np.uint8)  # 3..5: beyond the structures
    pixels = rng.integers(0, 256, (80, 90)).astype(np.uint8)
    kept = pixels.copy()
    for _ in range(10):
        plane = random_plane(rng, np.array([0.5, 0.0, 5.0]), 0.12, 90, 80)
        fast = an.apply(pixels, lab, plane, engine="fast")
        ref = an.apply(pixels, lab, plane, engine="reference")
        assert fast is not pixels and np.array_equal(pixels, kept)  # input untouched
        assert np.abs(fast.astype(int) - ref.astype(int)).max() <= 1
        assert (fast != ref).mean() < 1e-3
        assert (fast != pixels).any()


def test_an_unknown_engine_is_refused():
    with pytest.raises(ValueError, match="unknown render engine 'gpu'"):
        kn.check_engine("gpu")
    vol = Volume(np.zeros((4, 4, 4), np.uint8), [0, 0, 0], [1, 1, 1], np.eye(3))
    with pytest.raises(ValueError, match="unknown render engine"):
        reslice(vol, np.eye(4), 4, 4, engine="GPU")


def run_python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], env={**os.environ, **env}, capture_output=True, text=True,
        timeout=60,
    )  # fmt: skip


def test_missing_library_falls_back_to_the_reference_and_says_so_when_asked_for(tmp_path):
    code = (
        "from husp.cases import kernel as k\n"
        "print(k.default_engine())\n"
        "try:\n    k.check_engine('fast')\nexcept k.KernelLibraryError as e:\n    print(e)\n"
    )
    r = run_python(code, HUSP_RENDER_LIB=str(tmp_path / "nope.so"), HUSP_RENDER_ENGINE="")
    assert r.returncode == 0, r.stderr
    first, second = r.stdout.splitlines()
    assert first == "reference"
    assert "render kernels not built" in second and "nope.so" in second


def test_the_environment_picks_the_engine_and_a_bad_value_is_named():
    code = "from husp.cases import kernel as k\nprint(k.default_engine())"
    r = run_python(code, HUSP_RENDER_ENGINE="reference")
    assert r.returncode == 0 and r.stdout.strip() == "reference", r.stderr
    r = run_python(code, HUSP_RENDER_ENGINE="quick")
    assert r.returncode != 0 and "HUSP_RENDER_ENGINE='quick'" in r.stderr
