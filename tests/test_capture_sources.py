"""The capture's recorded video sources: a DICOM multi-frame cine (frame times from its
header) and a folder of stills with a timestamp table, played on the host clock at their
own times; their bad input refused with a clear message. And the temporal calibration on
its own: a known lag between two motion signals recovered, unrelated signals refused."""

import time

import numpy as np
import pytest

from husp.capture.calibration import estimate_lag
from husp.capture.video import VideoError, open_video


def _collect(src, timeout=20.0):
    src.start()
    got = []
    end = time.monotonic() + timeout
    while not src.finished and time.monotonic() < end:
        got += src.frames(timeout=0.05)
    got += src.frames(timeout=0.0)
    src.stop()
    return got


def _cine(path, frames, frame_time_ms=None, vector_ms=None, bits=8):
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.3.1"  # US multi-frame
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = meta.MediaStorageSOPClassUID
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.Modality = "US"
    n, h, w = frames.shape
    ds.Rows, ds.Columns, ds.NumberOfFrames = h, w, n
    ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
    ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = bits, bits, bits - 1, 0
    if frame_time_ms is not None:
        ds.FrameTime = frame_time_ms
    if vector_ms is not None:
        ds.FrameTimeVector = list(vector_ms)
    ds.PixelData = frames.astype(np.uint8 if bits == 8 else np.uint16).tobytes()
    ds.save_as(path, enforce_file_format=True)
    return path


def test_a_dicom_cine_plays_at_its_frame_times(tmp_path):
    rng = np.random.default_rng(2)
    frames = rng.integers(0, 255, (12, 24, 32), np.uint8)
    src = open_video(str(_cine(tmp_path / "clip.dcm", frames, frame_time_ms=40.0)))
    assert src.kind == "dicom" and src.frame_period_s == pytest.approx(0.040)
    got = _collect(src)
    assert [f.index for f in got] == list(range(12))
    assert np.array_equal(got[5].pixels, frames[5])
    assert np.diff([f.t_host_s for f in got]) == pytest.approx(0.040, abs=1e-6)

    steps = [0, 30, 30, 60, 30, 30, 30, 30, 30, 30, 30, 30]  # a frame time vector (ms)
    src = open_video(str(_cine(tmp_path / "vec.dcm", frames, vector_ms=steps)))
    t = np.array([f.t_host_s for f in _collect(src)])
    assert t - t[0] == pytest.approx(np.cumsum(steps) / 1e3, abs=1e-6)


def test_a_16_bit_or_broken_dicom_is_refused(tmp_path):
    bad = tmp_path / "broken.dcm"
    bad.write_bytes(b"\0" * 128 + b"DICM" + b"garbage" * 10)
    with pytest.raises(VideoError, match="cannot read DICOM pixels"):
        open_video(str(bad))
    deep = _cine(tmp_path / "deep.dcm", np.zeros((3, 8, 8)), frame_time_ms=30.0, bits=16)
    with pytest.raises(VideoError, match="a B-mode cine is 8-bit"):
        open_video(str(deep))


def test_a_folder_of_stills_plays_at_its_timestamps(tmp_path):
    import matplotlib.image

    rng = np.random.default_rng(3)
    rows = ["image,timestamp_s"]
    for i in range(6):
        img = rng.integers(0, 255, (20, 30), np.uint8)
        matplotlib.image.imsave(tmp_path / f"{i:03d}.png", img, cmap="gray", vmin=0, vmax=255)
        rows.append(f"{i:03d}.png,{100 + 0.05 * i:.3f}")
    (tmp_path / "timestamps.csv").write_text("\n".join(rows) + "\n")
    got = _collect(open_video(str(tmp_path)))
    assert len(got) == 6 and got[0].pixels.shape == (20, 30)
    assert np.diff([f.t_host_s for f in got]) == pytest.approx(0.05, abs=1e-6)

    (tmp_path / "timestamps.csv").write_text("image,timestamp_s\n000.png,1\n001.png,0.5\n")
    with pytest.raises(VideoError, match="increasing"):
        open_video(str(tmp_path))
    (tmp_path / "timestamps.csv").unlink()
    with pytest.raises(VideoError, match="needs timestamps.csv"):
        open_video(str(tmp_path))


def _speed_like(t, seed):
    rng = np.random.default_rng(seed)
    v = np.zeros_like(t)
    for _ in range(5):
        v += np.sin(2 * np.pi * rng.uniform(0.3, 2.0) * t + rng.uniform(0, 6.3))
    return np.abs(v)


@pytest.mark.parametrize("lag_ms", [-120.0, 0.0, 85.0, 170.0, 400.0])
def test_the_temporal_calibration_recovers_a_known_lag(lag_ms):
    lag = lag_ms / 1e3
    probe_t = np.arange(0.0, 10.0, 0.01)
    video_t = np.arange(0.5, 9.5, 1 / 30)
    rng = np.random.default_rng(1)
    video_v = 3.0 * _speed_like(video_t - lag, 7) + 0.1 * rng.standard_normal(len(video_t))
    est = estimate_lag(video_t, video_v, probe_t, _speed_like(probe_t, 7), 1 / 30)
    assert est.aligned, est
    assert est.lag_s == pytest.approx(lag, abs=0.005)
    assert est.correlation > 0.9 and est.sharpness > 0.3


def test_the_temporal_calibration_refuses_signals_that_do_not_match():
    probe_t = np.arange(0.0, 10.0, 0.01)
    video_t = np.arange(0.5, 9.5, 1 / 30)
    est = estimate_lag(video_t, _speed_like(video_t, 1), probe_t, _speed_like(probe_t, 2), 1 / 30)
    assert not est.aligned and est.lag_s is None
    assert "do not match" in est.reason or "not sharp" in est.reason
    flat = estimate_lag(video_t, np.ones(len(video_t)), probe_t, _speed_like(probe_t, 2), 1 / 30)
    assert not flat.aligned and "do not change" in flat.reason


def test_a_plus_sequence_gives_its_transforms_as_poses_at_its_times(shared):
    from husp.capture.poses import PoseError, open_poses

    plus = shared("data", "plus", "TestImages")
    src = open_poses(f"plus:{plus / 'SpinePhantomFreehand.igs.mha'}").start()
    got = []
    end = time.monotonic() + 20
    while src.state != "ended" and time.monotonic() < end:
        time.sleep(0.05)
        got += src.take()
    got += src.take()
    src.stop()
    assert len(got) == 21 and src.kind == "plus"
    host = np.array([s.t_host_s for s in got])
    assert host[-1] - host[0] == pytest.approx(src.times_s[-1], abs=0.1)  # played at its pace
    m = got[0].probe_to_recording
    assert np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-6)  # a rigid pose
    with pytest.raises(PoseError, match="cannot read the PLUS sequence"):
        open_poses(f"plus:{plus / 'WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha'}")


def test_probe_poses_are_restamped_on_the_probe_clock_without_the_lines_jitter():
    """Arrival stamps = the probe's time + an offset + a delay that is never negative
    (here up to 300 ms, bunched as a busy host reads); restamped, each pose is back at its
    probe time + the offset within a millisecond, across a re-plugged probe (clock reset)."""
    from husp.capture.clocks import restamp_on_probe_clock
    from husp.capture.poses import PoseSample

    rng = np.random.default_rng(4)
    probe = np.concatenate([np.arange(0, 6, 0.01), np.arange(0, 3, 0.01)])  # a reset
    offset = np.concatenate([np.full(600, 1000.0), np.full(300, 1007.5)])
    offset += 2e-5 * np.concatenate([np.arange(600), np.arange(300)]) * 0.01  # drift
    delay = rng.exponential(0.003, len(probe))
    delay[200:230] += np.linspace(0.3, 0.0, 30)  # a stall: 30 poses arrive together
    samples = [
        PoseSample(float(h), np.eye(4), float(p))
        for h, p in zip(probe + offset + delay, probe, strict=True)
    ]
    out = np.array([s.t_host_s for s in restamp_on_probe_clock(samples)])
    assert np.abs(out - (probe + offset)).max() < 0.001
    no_clock = [PoseSample(1.0, np.eye(4)), PoseSample(2.0, np.eye(4))]
    assert restamp_on_probe_clock(no_clock) == no_clock
