"""A DICOM multi-frame cine (an ultrasound clip exported by the scanner) as a video source:
pixels through pydicom, frame times from the header (FrameTimeVector, else FrameTime,
else CineRate / RecommendedDisplayFrameRate), played live at those times on the host
clock."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from husp.capture.video import PacedPlayer, VideoError, VideoSource


def is_dicom(path: Path) -> bool:
    """A DICOM file: the "DICM" magic after the 128-byte preamble, or a .dcm name."""
    try:
        with open(path, "rb") as f:
            head = f.read(132)
    except OSError:
        return False
    return head[128:132] == b"DICM" or path.suffix.lower() == ".dcm"


def frame_times_s(ds, n: int) -> np.ndarray:
    """Each frame's time (s from the first) from the cine's header."""
    vec = getattr(ds, "FrameTimeVector", None)
    if vec is not None and len(vec) == n:  # the first entry is 0, then the increments (ms)
        steps = np.asarray([float(v) for v in vec]) / 1e3
        steps[0] = 0.0
        if np.all(steps[1:] > 0):
            return np.cumsum(steps)
    for key, per_ms in (("FrameTime", True), ("CineRate", False)):
        v = getattr(ds, key, None)
        if v:
            period = float(v) / 1e3 if per_ms else 1.0 / float(v)
            if period > 0:
                return np.arange(n) * period
    rate = getattr(ds, "RecommendedDisplayFrameRate", None)
    return np.arange(n) / float(rate or 30.0)


class DicomCineSource(VideoSource):
    kind = "dicom"

    def __init__(self, path: Path, live: bool = True) -> None:
        super().__init__(str(path))
        self.live = live
        import pydicom
        from pydicom.errors import InvalidDicomError

        try:
            ds = pydicom.dcmread(path)
            px = ds.pixel_array
        except (InvalidDicomError, OSError, ValueError, AttributeError, RuntimeError) as e:
            raise VideoError(f"{path}: cannot read DICOM pixels ({e})") from e
        n = int(getattr(ds, "NumberOfFrames", 1) or 1)
        if n == 1:
            px = px[None]
        rgb = str(getattr(ds, "PhotometricInterpretation", "")).startswith(("RGB", "YBR"))
        if px.ndim != (4 if rgb else 3):
            raise VideoError(f"{path}: pixel array of shape {px.shape} is not a cine")
        if px.dtype != np.uint8:
            raise VideoError(f"{path}: {px.dtype} pixels; a B-mode cine is 8-bit")
        self.pixels = px
        self.times_s = frame_times_s(ds, n)
        if n > 1:
            self.frame_period_s = float(np.median(np.diff(self.times_s)))

    def _run(self) -> None:
        player = PacedPlayer(self)
        for i, t in enumerate(self.times_s):
            if not player.due(float(t)):
                if self._stop.is_set():
                    return
                continue
            self._deliver(np.asarray(self.pixels[i]), i, player.stamp(float(t)))
