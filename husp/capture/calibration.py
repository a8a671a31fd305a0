"""Temporal calibration: how far the video lags behind the probe, and how sure that is.

The method follows PLUS's (vtkPlusTemporalCalibrationAlgo): two motion signals stamped on
the same host clock, resampled on a common fine grid, normalised, and compared at every
candidate lag; a coarse search at the frame period, then a fine one at 1 ms around the best
lag. PLUS compares positions (a line's depth against the tracker's position); a HUSP probe
reports orientation, so the signals here are speeds: the images' frame-to-frame change
against the probe's angular-rate magnitude as the image plane feels it (the mean speed of
the plane's points, plane_speed), during a deliberate wiggle. The score is the
normalised cross-correlation (Pearson r over the overlap), and the peak is refined to a
sub-sample lag by a parabola through it and its neighbours.

lag > 0: the video is behind the probe (the frame stamped at host time t shows what the
probe did at t - lag). A frame is tagged with the pose at its stamp minus the lag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_LAG_S = 1.0  # searched both ways (a frame grabber and USB add tens to hundreds of ms)
FINE_STEP_S = 0.001
GRID_STEP_S = 0.002  # the common grid both signals are resampled on
MIN_CORRELATION = 0.5  # below this the peak is not trusted
MIN_SHARPNESS = 0.1  # the peak must stand this far above the best rival peak
# A still picture through a video codec still changes by a few thousandths of a grey level
# a frame (measured: at most 0.0004 on an H.264 still); a moving probe changes speckle by
# tenths to whole grey levels. Below this the images are taken as not changing at all.
STILL_GREY = 0.05


@dataclass
class LagEstimate:
    """The result: `aligned` says whether `lag_s` may be applied."""

    lag_s: float | None
    correlation: float  # Pearson r at the peak (1 = identical shape)
    sharpness: float  # peak r minus the best rival peak's (outside the main lobe)
    aligned: bool
    reason: str  # why it cannot align ('' when aligned)
    video_samples: int = 0
    probe_samples: int = 0

    def as_dict(self) -> dict:
        return {
            "lag_ms": None if self.lag_s is None else round(self.lag_s * 1e3, 2),
            "correlation": round(self.correlation, 4),
            "sharpness": round(self.sharpness, 4),
            "aligned": self.aligned,
            "reason": self.reason,
            "video_samples": self.video_samples,
            "probe_samples": self.probe_samples,
        }

    def text(self) -> str:
        if self.aligned:
            return (
                f"video lag {self.lag_s * 1e3:.1f} ms behind the probe "
                f"(correlation {self.correlation:.2f}, sharpness {self.sharpness:.2f})"
            )
        return f"cannot align video and probe: {self.reason}"


def image_motion(frames: np.ndarray, stamps_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The images' motion signal: mean absolute grey-level change between successive frames
    (N, H, W), per typical frame step, stamped half-way between them. Returns (times,
    values)."""
    stamps_s = np.asarray(stamps_s, dtype=float)
    if len(frames) < 2:
        return np.zeros(0), np.zeros(0)
    values = np.empty(len(frames) - 1)
    prev = frames[0].astype(np.int16)
    for i in range(1, len(frames)):
        cur = frames[i].astype(np.int16)
        values[i - 1] = float(np.abs(cur - prev).mean())
        prev = cur
    # per typical frame step: a frame the source dropped makes a longer step, not a spike
    dt = np.diff(stamps_s)
    step = float(np.median(dt)) if len(dt) else 1.0
    ok = dt > 1e-6
    return (0.5 * (stamps_s[1:] + stamps_s[:-1]))[ok], (values[ok] * step / dt[ok])


def plane_speed(
    matrices: np.ndarray,
    stamps_s: np.ndarray,
    width_mm: float,
    depth_mm: float,
    smooth_s: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The probe's motion signal: how fast the image plane moves, the mean speed (mm/s) of
    a grid of points over the image (width x depth, in the probe frame) between successive
    poses T_R<-b (N, 4, 4), stamped half-way. It is the probe's angular rate (and its
    slide) weighted as the image feels it: a tilt moves the deep part of the image most,
    a turn about the beam its sides. The poses should be on a uniform grid (PoseTrack.at):
    a host stamp's jitter would otherwise turn two poses that arrived in one read into a
    spike. `smooth_s`: a moving average over that long (the frame period, so that it
    averages as the frame-to-frame change does)."""
    stamps_s = np.asarray(stamps_s, dtype=float)
    if len(matrices) < 2:
        return np.zeros(0), np.zeros(0)
    yy, zz = np.meshgrid(np.linspace(-width_mm / 2, width_mm / 2, 9), np.linspace(0, depth_mm, 9))
    pts = np.stack([np.zeros(yy.size), yy.ravel(), zz.ravel(), np.ones(yy.size)], axis=1)
    moved = np.einsum("nij,pj->npi", matrices[:, :3, :], pts)  # (N, P, 3) in R
    step = np.linalg.norm(np.diff(moved, axis=0), axis=2).mean(axis=1)
    dt = np.diff(stamps_s)
    ok = dt > 1e-6
    t, v = (0.5 * (stamps_s[1:] + stamps_s[:-1]))[ok], step[ok] / dt[ok]
    if smooth_s > 0 and len(v) > 2:
        k = max(int(round(smooth_s / float(np.median(np.diff(t))))), 1)
        v = np.convolve(v, np.ones(k) / k, mode="same")
    return t, v


def _normalised(x: np.ndarray) -> np.ndarray | None:
    sd = float(x.std())
    if not np.isfinite(sd) or sd < 1e-9:
        return None
    return (x - x.mean()) / sd


def _correlation(grid: np.ndarray, video: np.ndarray, pt: np.ndarray, pv: np.ndarray, lag: float):
    """Pearson r between the video signal on `grid` and the probe signal at grid - lag, over
    the part of the grid where the shifted probe signal exists."""
    shifted = grid - lag
    inside = (shifted >= pt[0]) & (shifted <= pt[-1])
    if inside.sum() < 20:
        return -1.0
    a = video[inside]
    b = np.interp(shifted[inside], pt, pv)
    a = a - a.mean()
    b = b - b.mean()
    den = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / den) if den > 1e-12 else -1.0


def _side_lobe(scores: np.ndarray, best: int) -> float:
    """The highest score outside the main lobe (the run around the peak where the scores
    fall away from it on both sides): the best rival lag, whose height says how much the
    peak can be trusted. -1 when there is none."""
    lo = best
    while lo > 0 and scores[lo - 1] <= scores[lo]:
        lo -= 1
    hi = best
    while hi < len(scores) - 1 and scores[hi + 1] <= scores[hi]:
        hi += 1
    rest = np.concatenate([scores[:lo], scores[hi + 1 :]])
    return float(rest.max()) if len(rest) else -1.0


def estimate_lag(
    video_t: np.ndarray,
    video_v: np.ndarray,
    probe_t: np.ndarray,
    probe_v: np.ndarray,
    frame_period_s: float,
    max_lag_s: float = MAX_LAG_S,
) -> LagEstimate:
    """The lag of the video signal behind the probe signal (both (times s, values) on the
    host clock), with its confidence; `aligned` is False (and `reason` says why) when the
    signals hold too little motion or the peak is too weak or too flat to trust."""
    n_v, n_p = len(video_t), len(probe_t)

    def refuse(reason: str, r: float = 0.0, s: float = 0.0) -> LagEstimate:
        return LagEstimate(None, r, s, False, reason, n_v, n_p)

    if n_v < 20 or n_p < 20:
        return refuse(f"too few samples (video {n_v}, probe {n_p}; need 20 of each)")
    grid = np.arange(video_t[0], video_t[-1], GRID_STEP_S)
    video = np.interp(grid, video_t, video_v)
    v = _normalised(video)
    if v is None or float(np.max(video_v)) < STILL_GREY:
        return refuse("the images do not change (no motion in the video)")
    if _normalised(np.asarray(probe_v, dtype=float)) is None:
        return refuse("the probe did not move (no wiggle in the pose stream)")
    step = max(frame_period_s, GRID_STEP_S)
    coarse = np.arange(-max_lag_s, max_lag_s + step / 2, step)
    scores = np.array([_correlation(grid, v, probe_t, probe_v, lag) for lag in coarse])
    best = int(np.argmax(scores))
    fine = np.arange(coarse[best] - step, coarse[best] + step + FINE_STEP_S / 2, FINE_STEP_S)
    fine_scores = np.array([_correlation(grid, v, probe_t, probe_v, lag) for lag in fine])
    k = int(np.argmax(fine_scores))
    lag = float(fine[k])
    if 0 < k < len(fine) - 1:  # parabola through the peak and its neighbours
        y0, y1, y2 = fine_scores[k - 1 : k + 2]
        den = y0 - 2 * y1 + y2
        if den < 0:
            lag += float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5)) * FINE_STEP_S
    peak = float(fine_scores[k])
    side = _side_lobe(scores, best)
    sharpness = peak - side
    if peak < MIN_CORRELATION:
        return refuse(
            f"the motion signals do not match (peak correlation {peak:.2f} < "
            f"{MIN_CORRELATION}); wiggle the probe for a few seconds at the start",
            peak,
            sharpness,
        )
    if sharpness < MIN_SHARPNESS:
        return refuse(
            f"the correlation peak is not sharp (it stands {sharpness:.2f} above the next "
            f"peak, need {MIN_SHARPNESS}); wiggle irregularly, not in a steady rhythm",
            peak,
            sharpness,
        )
    if abs(lag) >= max_lag_s - step:
        return refuse(
            f"the best lag is at the edge of the search (±{max_lag_s:g} s)", peak, sharpness
        )
    return LagEstimate(lag, peak, sharpness, True, "", n_v, n_p)
