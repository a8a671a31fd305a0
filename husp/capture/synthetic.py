"""A synthetic scanner, for testing and benchmarking capture without hardware: a case's
images rendered by the image engine along a known pose stream (a wiggle), shown late by a
known lag on a scanner-like screen (menus, text, a coloured marker around the image), and
encoded to a video file with PyAV; the same pose stream written as a HUSP session
recording (the server recorder's format) to be played by `--probe replay:FILE`.

The frame at video time t shows the probe's pose at t - lag: the video is `lag` behind.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from husp.capture.screen import Region
from husp.cases.engine import ImageEngine
from husp.cases.format import Case
from husp.cases.geometry import ProbePose

SCREEN_W, SCREEN_H = 480, 360
UI_GREY = 40


@dataclass
class PoseStream:
    t_s: np.ndarray  # (N,)
    x_mm: np.ndarray
    y_mm: np.ndarray
    roll_deg: np.ndarray
    pitch_deg: np.ndarray
    yaw_deg: np.ndarray

    def at(self, t: float) -> ProbePose:
        """The pose at time t (linear between samples, held outside them)."""

        def f(v):
            return float(np.interp(t, self.t_s, v))

        return ProbePose(
            f(self.x_mm), f(self.y_mm), f(self.roll_deg), f(self.pitch_deg), f(self.yaw_deg)
        )


def wiggle(
    duration_s: float = 8.0,
    rate_hz: float = 100.0,
    seed: int = 0,
    amplitude_deg: float = 8.0,
    still: bool = False,
    centre: tuple[float, float] = (0.0, 0.0),
) -> PoseStream:
    """An irregular rock-and-tilt (the deliberate wiggle of a temporal calibration): each
    angle a sum of sinusoids of seeded frequencies (0.4-1.8 Hz) and phases, with a slow
    slide along the pad's x. `still`: no motion at all."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    angles = []
    for _ in range(3):
        a = np.zeros_like(t)
        for _ in range(4):
            f = rng.uniform(0.4, 1.8)
            a += np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) / 4
        angles.append(amplitude_deg * a)
    if still:
        angles = [np.zeros_like(t)] * 3
    slide = np.zeros_like(t) if still else 3.0 * np.sin(2 * np.pi * t / duration_s)
    y = np.full_like(t, centre[1])
    return PoseStream(t, centre[0] + slide, y, angles[0], angles[1], 0.5 * angles[2])


def screen_region(case: Case, mm_per_px: float) -> Region:
    """Where the image sits on the synthetic screen."""
    w = int(round(case.probe.width_mm / mm_per_px)) + 1
    h = int(round(case.probe.depth_mm / mm_per_px)) + 1
    if w + 100 > SCREEN_W or h + 60 > SCREEN_H:
        raise ValueError(f"image {w}x{h} px does not fit the {SCREEN_W}x{SCREEN_H} screen")
    return Region(80, 40, w, h)


def _screen(image: np.ndarray, region: Region) -> np.ndarray:
    """A scanner's screen around the image: flat grey menus, white text blocks, a cyan
    orientation marker, a depth scale of white ticks."""
    s = np.full((SCREEN_H, SCREEN_W, 3), UI_GREY, np.uint8)
    s[:24, :] = 70  # title bar
    for i in range(6):  # "text": white bars in the title bar and the side menu
        s[8:14, 10 + 40 * i : 40 + 40 * i] = 235
        s[60 + 30 * i : 68 + 30 * i, 10:60] = 235
    r = region
    s[r.y : r.y + r.h, r.x : r.x + r.w] = image[..., None]
    s[r.y + 2 : r.y + 10, r.x + 3 : r.x + 11] = (0, 220, 255)  # orientation marker
    for k in range(0, r.h, 20):  # depth scale ticks right of the image
        s[r.y + k : r.y + k + 2, r.x + r.w + 4 : r.x + r.w + 10] = 255
    return s


def render_video(
    case: Case,
    poses: PoseStream,
    lag_s: float,
    path: Path,
    fps: float = 30.0,
    mm_per_px: float = 0.2,
    duration_s: float | None = None,
    frozen: bool = False,
    faststart: bool = False,
) -> Region:
    """Encode the screen video (H.264 in mp4) of `case` along `poses`, `lag_s` late; returns
    the image's region on the screen. `frozen`: every frame shows the first pose.
    `faststart`: the index at the front (so that a file cut short still opens, and fails
    where it was cut, as a grabber that goes away does)."""
    import av

    from husp.cases.format import ProbeGeometry

    case = _with_probe(case, ProbeGeometry(case.probe.width_mm, case.probe.depth_mm, mm_per_px))
    engine = ImageEngine(case, source="reslice" if case.volume is not None else "frame")
    region = screen_region(case, mm_per_px)
    duration_s = float(poses.t_s[-1]) if duration_s is None else duration_s
    n = int(duration_s * fps)
    rate = Fraction(fps).limit_denominator(1001)
    options = {"movflags": "faststart"} if faststart else {}
    with av.open(str(path), "w", format="mp4", options=options) as out:
        stream = out.add_stream("libx264", rate=rate)
        stream.width, stream.height, stream.pix_fmt = SCREEN_W, SCREEN_H, "yuv420p"
        stream.options = {"crf": "18", "preset": "veryfast"}
        for k in range(n):
            t = 0.0 if frozen else k / fps - lag_s
            img = engine.render(poses.at(t)).pixels
            frame = av.VideoFrame.from_ndarray(_screen(img, region), format="rgb24")
            frame.pts = k
            frame.time_base = 1 / rate
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    return region


def _with_probe(case: Case, probe) -> Case:
    import dataclasses

    return dataclasses.replace(case, probe=probe)


def write_recording(poses: PoseStream, path: Path) -> Path:
    """The pose stream as a HUSP session recording (husp.server.sources.Recorder's lines)."""
    from husp.server.sources import RECORDING_FORMAT, RECORDING_VERSION

    lines = [
        json.dumps({"format": RECORDING_FORMAT, "version": RECORDING_VERSION, "units": "mm, deg"})
    ]
    for i, t in enumerate(poses.t_s):
        row = {"t_s": round(float(t), 6)}
        for k in ("x_mm", "y_mm", "roll_deg", "pitch_deg", "yaw_deg"):
            row[k] = round(float(getattr(poses, k)[i]), 4)
        lines.append(json.dumps(row))
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)
