"""Cropping a recording to its image: the box outside which every frame is black or
constant, and a crop that keeps every pixel where it was in the recording frame."""

import dataclasses

import numpy as np
import pytest

from husp.cases import CaseError, load_case
from husp.cases.crop import content_box, crop_case
from husp.cases.engine import ImageEngine
from husp.cases.geometry import frame_probe_poses, invert_rigid
from husp.cli import main
from tests.cases_fixtures import tiny_case

BOX = (7, 4, 27, 19)  # the image inside the bordered frames below


def bordered_case(n=5):
    """The tiny case's frames in 40 x 24 px with a black border, a constant grey caption in
    the border and a constant bright line above the image (a scanner's screen)."""
    case = tiny_case(with_volume=False)
    rng = np.random.default_rng(9)
    x0, y0, x1, y1 = BOX
    px = np.zeros((n, 24, 40), np.uint8)
    px[:, y0:y1, x0:x1] = rng.integers(20, 255, (n, y1 - y0, x1 - x0))
    px[:, 20:23, 1:12] = 180  # a caption: bright but the same in every frame
    px[:, 2, x0:x1] = 250  # a frozen line above the image
    m = np.zeros((n, 4, 4))
    for k in range(n):
        m[k] = [[0, 0, 0, 2.0 * k], [0.5, 0, 0, -9.75], [0, 0.5, 0, -2.0], [0, 0, 0, 1]]
    frames = dataclasses.replace(case.frames, pixels=px, image_to_recording=m)
    return dataclasses.replace(
        case, frames=frames, polygons={1: {"nerve": [np.array([[10.0, 8.0], [20.0, 15.0]])]}}
    )


def test_the_box_is_the_image_inside_the_borders():
    assert content_box(bordered_case()) == BOX


def test_one_frame_counts_only_black_as_border():
    case = bordered_case(n=1)
    case.frames.pixels[:, 20:23, 1:12] = 0
    case.frames.pixels[:, 2, :] = 0
    assert content_box(case) == BOX


def test_cropping_keeps_every_pixel_in_place():
    case = bordered_case()
    x0, y0, x1, y1 = BOX
    out = crop_case(case, BOX)
    np.testing.assert_array_equal(out.frames.pixels, case.frames.pixels[:, y0:y1, x0:x1])
    for k in range(case.frames.count):
        for u, v in ((0, 0), (5, 3), (x1 - x0 - 1, y1 - y0 - 1)):
            np.testing.assert_allclose(
                out.frames.image_to_recording[k] @ [u, v, 0, 1],
                case.frames.image_to_recording[k] @ [u + x0, v + y0, 0, 1],
            )
    assert out.probe.width_mm == pytest.approx((x1 - x0 - 1) * 0.5)
    assert out.probe.depth_mm == pytest.approx((y1 - y0 - 1) * 0.5)
    np.testing.assert_allclose(out.polygons[1]["nerve"][0], [[3.0, 4.0], [13.0, 11.0]])
    assert out.provenance["crop"]["box_px"] == list(BOX)


def test_the_cropped_skin_line_lies_on_the_pad():
    """The contact point of each cropped frame (its new top row) is on the pad plane, so the
    frame's pose is the probe on the skin, not above it."""
    out = crop_case(bordered_case(), BOX)
    m_pad = invert_rigid(out.pad.pad_to_recording)[None] @ out.frames.image_to_recording
    pos, _ = frame_probe_poses(m_pad, out.frames.width)
    np.testing.assert_allclose(pos[:, 2], 0.0, atol=1e-9)
    e = ImageEngine(out)
    for k in range(out.frames.count):
        assert e.render(e.frame_pose(k)).frame_index == k


@pytest.mark.parametrize(
    ("box", "message"),
    [
        ((0, 0, 41, 24), "not inside the 40x24 px frames"),
        ((10, 5, 5, 20), "need 0 <= x0 < x1"),
        ((0, 0, 4, 20), "under 8 px a side"),
        (("a", 0, 4, 20), "a box is \\(x0, y0, x1, y1\\) pixels"),
    ],
)
def test_bad_boxes_are_refused(box, message):
    with pytest.raises(CaseError, match=message):
        crop_case(bordered_case(), box)


def test_an_empty_recording_has_no_box():
    case = bordered_case()
    case.frames.pixels[:] = 0
    with pytest.raises(CaseError, match="no image found: every pixel is black or constant"):
        content_box(case)


def test_a_case_without_frames_cannot_be_cropped():
    with pytest.raises(CaseError, match="cropping needs tagged frames"):
        content_box(tiny_case(with_frames=False))


def test_the_real_recording_crops_to_its_image(shared, tmp_path, capsys):
    """BoneUltrasound_L14: 820 x 616 px, the image is the 40 mm wide middle; the crop takes
    the black sides and the black top row away."""
    seq = shared("data", "plus", "TestImages", "BoneUltrasound_L14.igs.mha")
    cfg = shared("data", "plus", "ConfigFiles", "BoneUltrasound_L14_config.xml")
    args = ["import", str(seq), "--config", str(cfg), "--quiet", "--crop", "auto"]
    assert main([*args, "--out", str(tmp_path / "bone")]) == 0
    assert "cropped to x 177..644, y 3..615 px" in capsys.readouterr().out
    case = load_case(tmp_path / "bone")
    px = case.frames.pixels
    assert px.shape[1:] == (612, 467)
    assert case.probe.width_mm == pytest.approx(39.8, abs=0.2)  # the L14's 40 mm array
    assert px[:, :, :3].max() > 0 and px[:, :, -3:].max() > 0  # no black column left
    assert (px[:, 0, :] > 0).mean() > 0.5  # the top row is image (the skin), not border


def test_the_import_command_refuses_a_bad_box(shared, tmp_path, capsys):
    seq = shared("data", "plus", "TestImages", "BoneUltrasound_L14.igs.mha")
    args = ["import", str(seq), "--quiet", "--crop", "1,2,3", "--out", str(tmp_path / "b")]
    assert main(args) == 1
    assert "give auto or x0,y0,x1,y1" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
