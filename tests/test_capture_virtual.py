"""`husp capture --probe virtual:STREAM`: the poses from the real huspd over its chip
emulator (read on its pseudo-terminal like a probe), fed a wiggle; the video rendered from
a bundled case along the same wiggle, 170 ms late. The capture recovers the lag within one
frame period and tags the frames with the probe's (fused) orientation within the case's
tolerances. The virtual probe is stopped mid-capture in a second test: the frames are kept
and the end of the poses is marked."""

import numpy as np
import pytest

from husp.capture.part import read_part
from husp.capture.synthetic import PoseStream, render_video
from husp.cases import load_case
from husp.rotations import rotation_angle_deg
from husp.sim.motion import KeyframeMotion, truth
from husp.sim.stream import MIN_RATE_HZ, write_stream
from tests.capture_fixtures import FPS, bundled_case, run_capture, tagged_poses
from tests.conftest import require_huspd

LAG_S = 0.170
DURATION_S = 6.0


def _wiggle_motion(seed: int = 5) -> KeyframeMotion:
    """Roll, pitch and yaw through seeded keyframes every 0.4 s (up to ±6°)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, DURATION_S + 1.0, 0.4)
    ang = rng.uniform(-6.0, 6.0, (len(t), 3))
    ang[0] = 0.0
    return KeyframeMotion(t, ang, name="wiggle")


@pytest.fixture(scope="module")
def virtual_film(tmp_path_factory):
    require_huspd()
    d = tmp_path_factory.mktemp("vfilm")
    motion = _wiggle_motion()
    t = np.arange(0.0, motion.duration, 1.0 / MIN_RATE_HZ)
    tr = truth(motion, t)
    write_stream(d / "wiggle.csv", t, tr.gyr, tr.acc, tr.mag, tr.euler)
    e = np.degrees(tr.euler)
    z = np.zeros_like(t)
    poses = PoseStream(t, z, z, e[:, 0], e[:, 1], e[:, 2] - e[0, 2])
    case = bundled_case(d)
    render_video(case, poses, LAG_S, d / "scan.mp4", fps=FPS, duration_s=DURATION_S)
    return {"dir": d, "case": case, "poses": poses}


def test_capture_with_the_virtual_probe_recovers_the_lag(virtual_film, tmp_path):
    d = virtual_film["dir"]
    out = tmp_path / "virtual"
    r = run_capture(
        "--video", str(d / "scan.mp4"), "--probe", f"virtual:{d / 'wiggle.csv'}",
        "--out", str(out), "--depth-mm", "30", "--keep-part",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    part = read_part(tmp_path / "virtual.part")
    # the motion stream's time 0 on the host clock: huspd stamps each ATTITUDE with its own
    # time since its start (= the stream's time); the least delayed frame tells it best
    stream_t0 = min(p.t_host_s - p.t_probe_s for p in part.poses)
    true_lag = LAG_S + float(part.stamps_s[0]) - stream_t0
    case = load_case(out)
    cal = case.provenance["capture"]["temporal_calibration"]
    assert cal["aligned"], cal
    assert abs(cal["lag_ms"] / 1e3 - true_lag) < 1.0 / FPS, (cal, true_lag)
    print(f"virtual probe: lag true {true_lag * 1e3:.1f} ms, found {cal['lag_ms']} ms")

    tol_deg = min(t.tolerance_deg for t in virtual_film["case"].targets)
    _, rot = tagged_poses(case)
    worst = 0.0
    for k, n in enumerate(case.frames.source_index):  # frame n shows the stream at n/FPS - lag
        truth_pose = virtual_film["poses"].at(n / FPS - LAG_S)
        a = float(rotation_angle_deg(rot[k], truth_pose.rotation()))
        assert a <= tol_deg, (k, n, a)
        worst = max(worst, a)
    # (the fused attitude's own error is in it: a few degrees, most of it the heading's)
    print(f"virtual probe: worst tagged orientation error {worst:.2f} deg")


def test_a_probe_that_goes_away_mid_capture_leaves_the_frames_and_a_marked_gap(
    virtual_film, tmp_path
):
    """The probe on its serial line (here huspd's pty, as a USB probe's would be) ends
    90 frames (3 s) into a 6 s capture: the capture goes on, keeps every frame, and marks the frames
    after it as untagged and the probe as lost."""
    import threading
    import time

    from husp.probe.virtual import VirtualProbe

    d = virtual_film["dir"]
    out = tmp_path / "lost"
    lines = tmp_path / "lost.part" / "frames.jsonl"

    def stop_after_90_frames(probe):
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if lines.exists() and len(lines.read_text().splitlines()) >= 90:
                break
            time.sleep(0.05)
        probe.stop()

    with VirtualProbe(stream=d / "wiggle.csv", rate_hz=100.0) as probe:
        threading.Thread(target=stop_after_90_frames, args=(probe,)).start()
        r = run_capture(
            "--video", str(d / "scan.mp4"), "--probe", probe.port,
            "--out", str(out), "--depth-mm", "30", "--lag-ms", "170",
        )  # fmt: skip
        code = probe.process.poll()
    assert r.returncode == 0, (r.stderr, code)
    assert "probe lost" in r.stderr and "without a pose" in r.stderr, r.stderr
    case = load_case(out)
    cap = case.provenance["capture"]
    assert any(e["what"] == "probe lost" for e in case.provenance["events"])
    assert cap["untagged"][-1]["to_s"] > DURATION_S - 0.5
    assert 2.0 < cap["untagged"][-1]["from_s"] < 5.5  # stopped after 90 frames were on disk
    part = read_part(tmp_path / "lost.part")
    assert len(part.stamps_s) >= DURATION_S * FPS - 2 - case.provenance["video_dropped"]
    assert case.frames.count + cap["frames_untagged"] == len(part.stamps_s)
