"""`husp capture` end to end without hardware: a video of a bundled case rendered by the
image engine along a known wiggle, shown 170 ms late on a scanner-like screen, encoded with
PyAV to mp4 and played live; the poses from a HUSP recording played at its pace. The
capture must find the image on the screen, recover the lag within one frame period and tag
every frame with a pose within the case's tolerances; a video without motion cannot be
aligned and says so; a pose stream with a gap and an early end leaves marked gaps."""

import json
import signal
import subprocess
import time

import numpy as np
import pytest

from husp.capture.part import read_part
from husp.capture.synthetic import render_video, wiggle, write_recording
from husp.cases import load_case
from husp.rotations import rotation_angle_deg
from tests.capture_fixtures import FPS, bundled_case, capture_cmd, run_capture, tagged_poses

LAG_S = 0.170
DURATION_S = 6.0


@pytest.fixture(scope="module")
def film(tmp_path_factory):
    d = tmp_path_factory.mktemp("film")
    case = bundled_case(d)
    poses = wiggle(DURATION_S, seed=3)
    region = render_video(case, poses, LAG_S, d / "scan.mp4", fps=FPS)
    render_video(case, poses, LAG_S, d / "still.mp4", fps=FPS, duration_s=4.0, frozen=True)
    render_video(case, poses, LAG_S, d / "cut.mp4", fps=FPS, duration_s=4.0, faststart=True)
    data = (d / "cut.mp4").read_bytes()
    (d / "cut.mp4").write_bytes(data[: len(data) // 2])  # the video goes away half-way
    write_recording(poses, d / "poses.jsonl")
    return {"dir": d, "case": case, "poses": poses, "region": region}


def _true_lag_s(part_dir) -> float:
    """The seeded lag plus the offset between the two streams' starts on the host clock:
    the video's frame 0 and the recording's row 0 (both at their stream's time 0)."""
    data = read_part(part_dir)
    return LAG_S + float(data.stamps_s[0] - data.poses[0].t_host_s)


def test_capture_recovers_the_lag_and_tags_every_frame_within_tolerance(film, tmp_path):
    out = tmp_path / "captured"
    depth = film["case"].probe.depth_mm
    r = run_capture(
        "--video", str(film["dir"] / "scan.mp4"),
        "--probe", f"replay:{film['dir'] / 'poses.jsonl'}",
        "--out", str(out), "--depth-mm", f"{depth}", "--keep-part",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "video lag" in r.stderr and "correlation" in r.stderr

    true_lag = _true_lag_s(tmp_path / "captured.part")
    case = load_case(out)
    cal = case.provenance["capture"]["temporal_calibration"]
    assert cal["aligned"]
    assert abs(cal["lag_ms"] / 1e3 - true_lag) < 1.0 / FPS, (cal, true_lag)

    # the image region found on the screen is the image (the depth scale's ticks beside it
    # may be taken in: a few pixels)
    x, y, w, h = case.provenance["region"]
    reg = film["region"]
    assert abs(x - reg.x) <= 5 and abs(y - reg.y) <= 5
    assert abs(w - reg.w) <= 8 and abs(h - reg.h) <= 8

    # every frame after the probe's first pose is tagged, each within the tolerances
    n_video = int(DURATION_S * FPS)
    dropped = case.provenance["video_dropped"]  # a loaded machine may fall > 0.5 s behind
    assert case.frames.count >= n_video - dropped - int(np.ceil((true_lag + 0.1) * FPS))
    tol_mm = min(t.tolerance_mm for t in film["case"].targets)
    tol_deg = min(t.tolerance_deg for t in film["case"].targets)
    pos, rot = tagged_poses(case)
    worst = 0.0
    for k, n in enumerate(case.frames.source_index):
        truth = film["poses"].at(n / FPS - LAG_S)
        d = np.hypot(pos[k, 0] - truth.x_mm, pos[k, 1] - truth.y_mm)
        a = float(rotation_angle_deg(rot[k], truth.rotation()))
        assert d <= tol_mm and a <= tol_deg, (k, n, d, a)
        worst = max(worst, a)
    # and well within them: this wiggle's frames tagged without the lag are up to ~9° off
    assert worst <= 0.2 * tol_deg, worst


def test_a_video_without_motion_cannot_be_aligned(film, tmp_path):
    out = tmp_path / "still"
    r = run_capture(
        "--video", str(film["dir"] / "still.mp4"),
        "--probe", f"replay:{film['dir'] / 'poses.jsonl'}",
        "--out", str(out), "--depth-mm", "30",
    )  # fmt: skip
    assert r.returncode == 3, r.stderr
    assert "cannot align" in r.stderr and "do not change" in r.stderr
    assert not (out / "case.json").exists()
    part = read_part(tmp_path / "still.part")  # nothing lost: every frame and pose kept
    assert len(part.stamps_s) >= 4.0 * FPS - 2 and len(part.poses) > 300

    # with the lag given, the same recording makes a case
    r = run_capture("--finish", str(tmp_path / "still.part"), "--out", str(out), "--lag-ms", "170")
    assert r.returncode == 0, r.stderr
    case = load_case(out)
    assert case.provenance["capture"]["lag_applied_ms"] == 170
    assert not case.provenance["capture"]["temporal_calibration"]["aligned"]


def test_a_pose_stream_with_a_gap_and_an_early_end_leaves_marked_gaps(film, tmp_path):
    rows = (film["dir"] / "poses.jsonl").read_text().splitlines()
    header, body = rows[0], [json.loads(x) for x in rows[1:]]
    keep = [r for r in body if r["t_s"] < 2.5 or 3.5 <= r["t_s"] < 4.5]  # away 1 s, then gone
    cut = tmp_path / "cut.jsonl"
    cut.write_text("\n".join([header] + [json.dumps(r) for r in keep]) + "\n")
    out = tmp_path / "gappy"
    r = run_capture(
        "--video", str(film["dir"] / "scan.mp4"), "--probe", f"replay:{cut}",
        "--out", str(out), "--depth-mm", "30", "--lag-ms", "170",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "(gap)" in r.stderr and "without a pose" in r.stderr
    case = load_case(out)
    cap = case.provenance["capture"]
    (gap,) = cap["probe_gaps"]
    assert 2.3 < gap["from_s"] < 2.7 and 3.3 < gap["to_s"] < 3.7
    spans = cap["untagged"]
    assert any(s["from_s"] < 2.9 and s["to_s"] > 3.3 for s in spans)  # the gap (+ lag)
    assert spans[-1]["to_s"] > 5.5  # the end, after the probe stopped
    assert any(e["what"] == "probe ended" for e in case.provenance["events"])
    assert cap["frames_tagged"] + cap["frames_untagged"] >= DURATION_S * FPS - 2
    # the untagged frames stay in the part folder
    assert len(read_part(tmp_path / "gappy.part").stamps_s) == case.frames.count + sum(
        s["last"] - s["first"] + 1 for s in spans
    )


def test_ctrl_c_stops_safely_and_keeps_the_frames(film, tmp_path):
    out = tmp_path / "stopped"
    proc = subprocess.Popen(
        capture_cmd(
            "--video",
            str(film["dir"] / "scan.mp4"),
            "--probe",
            f"replay:{film['dir'] / 'poses.jsonl'}",
            "--out",
            str(out),
            "--depth-mm",
            "30",
            "--lag-ms",
            "170",
        ),  # fmt: skip
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = tmp_path / "stopped.part" / "frames.jsonl"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if lines.exists() and len(lines.read_text().splitlines()) >= 75:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "stopped (Ctrl+C)" in err
    case = load_case(out)
    assert case.provenance["stopped_by"] == "Ctrl+C"
    assert 60 <= case.frames.count < DURATION_S * FPS - 10


def test_a_video_that_goes_away_mid_capture_keeps_what_came(film, tmp_path):
    out = tmp_path / "cut"
    r = run_capture(
        "--video", str(film["dir"] / "cut.mp4"),
        "--probe", f"replay:{film['dir'] / 'poses.jsonl'}",
        "--out", str(out), "--depth-mm", "30", "--lag-ms", "170",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "video lost" in r.stderr and "stopped (video lost)" in r.stderr
    case = load_case(out)
    assert case.provenance["stopped_by"] == "video lost"
    (lost,) = [e for e in case.provenance["events"] if e["what"] == "video lost"]
    assert "Invalid data" in lost["detail"]
    assert 20 <= case.frames.count < 4.0 * FPS - 20  # the frames before the cut, tagged
