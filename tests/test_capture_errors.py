"""`husp capture`'s errors: a missing or unopenable capture device, an unreadable video, a
missing probe port, a bad recording, bad screen options; each a clear message and exit 2,
nothing left half-made."""

import numpy as np
import pytest

from husp.capture.screen import Region, ScreenError, find_region, overlay_mask
from tests.capture_fixtures import run_capture


def _noise_video(path, frames=20):
    import av

    rng = np.random.default_rng(0)
    with av.open(str(path), "w") as out:
        s = out.add_stream("libx264", rate=30)
        s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
        for k in range(frames):
            f = av.VideoFrame.from_ndarray(rng.integers(0, 255, (48, 64, 3), np.uint8), "rgb24")
            f.pts = k
            for p in s.encode(f):
                out.mux(p)
        for p in s.encode():
            out.mux(p)
    return path


def _fails(tmp_path, *args, needle):
    out = tmp_path / "case"
    r = run_capture(*args, "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert not (out / "case.json").exists()
    return r


def test_a_missing_capture_device_says_so(tmp_path):
    _fails(
        tmp_path, "--video", "/dev/video-husp-none", "--probe", "virtual", "--depth-mm", "30",
        needle="/dev/video-husp-none: no such capture device",
    )  # fmt: skip


def test_a_device_that_is_not_a_grabber_cannot_be_opened(tmp_path):
    _fails(
        tmp_path, "--video", "/dev/null", "--probe", "virtual", "--depth-mm", "30",
        needle="/dev/null: cannot open it as a capture device",
    )  # fmt: skip


def test_an_unreadable_video_file_says_so(tmp_path):
    bad = tmp_path / "scan.mp4"
    bad.write_bytes(b"not a video at all" * 100)
    _fails(
        tmp_path, "--video", str(bad), "--probe", "virtual", "--depth-mm", "30",
        needle="cannot read it as a video file",
    )  # fmt: skip
    _fails(
        tmp_path, "--video", str(tmp_path / "none.mp4"), "--probe", "virtual",
        "--depth-mm", "30", needle="no such file, folder or device",
    )  # fmt: skip


def test_a_missing_probe_port_and_a_bad_recording_say_so(tmp_path):
    video = _noise_video(tmp_path / "noise.mp4")
    _fails(
        tmp_path, "--video", str(video), "--probe", "/dev/ttyHUSPnone", "--depth-mm", "30",
        needle="/dev/ttyHUSPnone: no such serial port",
    )  # fmt: skip
    bad = tmp_path / "poses.jsonl"
    bad.write_text('{"format": "something else"}\n')
    _fails(
        tmp_path, "--video", str(video), "--probe", f"replay:{bad}", "--depth-mm", "30",
        needle="not a HUSP session recording",
    )  # fmt: skip


def test_bad_screen_options_say_so(tmp_path):
    video = _noise_video(tmp_path / "noise.mp4")
    base = ("--video", str(video), "--probe", "virtual")
    _fails(tmp_path, *base, needle="give the pixel spacing")
    _fails(tmp_path, *base, "--depth-mm", "-3", needle="must be a positive number")
    _fails(tmp_path, *base, "--scale-points", "1,2,3", "--scale-mm", "10", needle="x1,y1,x2,y2")
    _fails(tmp_path, *base, "--scale-points", "1,2,1,2", "--scale-mm", "10", needle="apart")
    _fails(tmp_path, *base, "--scale-points", "1,2,1,40", needle="go together")
    _fails(tmp_path, *base, "--depth-mm", "30", "--region", "1,2,3", needle="x,y,w,h")


def test_an_occupied_output_or_part_folder_is_never_overwritten(tmp_path):
    video = _noise_video(tmp_path / "noise.mp4")
    (tmp_path / "case").mkdir()
    (tmp_path / "case" / "keep.txt").write_text("mine")
    _fails(
        tmp_path, "--video", str(video), "--probe", "virtual", "--depth-mm", "30",
        needle="exists and is not empty",
    )  # fmt: skip
    assert (tmp_path / "case" / "keep.txt").read_text() == "mine"


def test_spacing_from_two_scale_points_and_from_depth():
    from husp.capture.screen import spacing_from_depth, spacing_from_scale

    assert spacing_from_scale("10,20,10,120", 10.0) == pytest.approx(0.1)
    assert spacing_from_scale("0,0,30,40", 5.0) == pytest.approx(0.1)
    assert spacing_from_depth(30.0, Region(0, 0, 200, 301)) == pytest.approx(0.1)
    with pytest.raises(ScreenError, match="does not fit"):
        Region(10, 10, 100, 100).check_inside(64, 48)


def test_the_region_is_the_textured_part_and_overlays_are_masked():
    rng = np.random.default_rng(1)
    screen = np.full((120, 160, 3), 30, np.uint8)
    screen[20:100, 40:130] = rng.integers(0, 200, (80, 90, 1), np.uint8)  # speckle
    screen[5:12, 5:60] = 240  # a line of "text" in the menu
    screen[25:30, 45:50] = (255, 0, 200)  # a coloured marker on the image
    r = find_region([screen])
    assert (r.x, r.y, r.w, r.h) == (40, 20, 90, 80)
    mask = overlay_mask(r.crop(screen))
    assert mask[5:10, 5:10].all()  # the marker, in region coordinates
    assert mask.sum() < 100  # and little else
    flat = np.full((120, 160, 3), 30, np.uint8)
    with pytest.raises(ScreenError, match="no image region"):
        find_region([flat])


def test_a_port_that_sends_no_pose_says_so_and_leaves_nothing(tmp_path, monkeypatch):
    """A serial port (a pseudo-terminal here) where no probe speaks: a clear message after
    the wait for the first pose, and no part folder left in the way of the next try."""
    import os

    from husp.capture import recorder

    monkeypatch.setattr(recorder, "FIRST_POSE_TIMEOUT_S", 1.0)
    video = _noise_video(tmp_path / "noise.mp4")
    master, slave = os.openpty()
    try:
        _fails(
            tmp_path, "--video", str(video), "--probe", os.ttyname(slave), "--depth-mm", "30",
            needle="no pose within 1 s",
        )  # fmt: skip
    finally:
        os.close(master)
        os.close(slave)
    assert not (tmp_path / "case.part").exists()


def test_finishing_a_folder_that_is_not_a_capture_says_so(tmp_path):
    (tmp_path / "junk").mkdir()
    _fails(tmp_path, "--finish", str(tmp_path / "junk"), needle="not a capture part folder")
