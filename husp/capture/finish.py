"""Finishing a capture: the part folder in, the lag found (or given), the case written.

Each frame is tagged with the pose at its host stamp minus the video's lag (the pose track
interpolated there; a probe's poses are first restamped on its own clock, see
husp.capture.clocks). A frame with no pose at that time (before the first pose, after the
last, in a gap when the probe was away) stays untagged: it is not put into the case (it
has no place to be shown), it is counted and its stretch marked in the case's provenance
(`capture.untagged`), and the part folder, which keeps it, is kept. When the streams
cannot be aligned and no `--lag-ms` is given, no frame is tagged and no case is written:
the part folder keeps everything for a second `--finish` with a lag.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from husp.capture.calibration import LagEstimate, estimate_lag, image_motion, plane_speed
from husp.capture.clocks import restamp_on_probe_clock
from husp.capture.part import PartData
from husp.capture.track import PoseTrack
from husp.cases.format import Case, Frames, Teaching, save_case
from husp.cases.geometry import image_to_probe_matrix
from husp.cases.importers import fit_pad_mapping, probe_geometry_of

PROBE_GRID_S = 0.005  # the probe's orientation is resampled at this step for its rate


@dataclass
class FinishResult:
    lag: LagEstimate
    lag_applied_s: float | None
    tagged: int = 0
    untagged: int = 0
    untagged_spans: list[dict] = field(default_factory=list)
    probe_gaps: list[dict] = field(default_factory=list)
    case_dir: Path | None = None
    part_kept: bool = True
    mm_per_px: float | None = None

    def report(self) -> dict:
        return {
            "temporal_calibration": self.lag.as_dict(),
            "lag_applied_ms": None
            if self.lag_applied_s is None
            else round(self.lag_applied_s * 1e3, 2),
            "frames_tagged": self.tagged,
            "frames_untagged": self.untagged,
            "untagged": self.untagged_spans,
            "probe_gaps": self.probe_gaps,
        }


def measure_lag(
    data: PartData, track: PoseTrack, frame_period_s: float, mm_per_px: float
) -> LagEstimate:
    vt, vv = image_motion(data.pixels, data.stamps_s)
    pt, pv = np.zeros(0), np.zeros(0)
    if len(track) >= 2:  # the orientation on a uniform grid, then its rate
        grid = np.arange(track.times[0], track.times[-1], PROBE_GRID_S)
        mats, valid = track.at(grid)
        h, w = data.pixels.shape[1:]
        pt, pv = plane_speed(
            mats[valid], grid[valid], (w - 1) * mm_per_px, (h - 1) * mm_per_px, frame_period_s
        )
    return estimate_lag(vt, vv, pt, pv, frame_period_s)


def _spans(flags: np.ndarray, stamps: np.ndarray, t0: float) -> list[dict]:
    """Runs of True in `flags` as {first, last frame, from_s, to_s after the start}."""
    out = []
    i = 0
    while i < len(flags):
        if flags[i]:
            j = i
            while j + 1 < len(flags) and flags[j + 1]:
                j += 1
            out.append(
                {
                    "first": i,
                    "last": j,
                    "from_s": round(float(stamps[i] - t0), 3),
                    "to_s": round(float(stamps[j] - t0), 3),
                }
            )
            i = j + 1
        else:
            i += 1
    return out


def finish(
    data: PartData,
    out_dir: Path,
    mm_per_px: float,
    lag_ms: float | None = None,
    title: str | None = None,
    keep_part: bool = False,
) -> FinishResult:
    track = PoseTrack(restamp_on_probe_clock(data.poses))
    period = float(data.meta.get("frame_period_s") or 1 / 30)
    lag = measure_lag(data, track, period, mm_per_px)
    applied = lag_ms / 1e3 if lag_ms is not None else (lag.lag_s if lag.aligned else None)
    res = FinishResult(lag, applied, mm_per_px=mm_per_px)
    n = len(data.stamps_s)
    t0 = float(data.stamps_s[0]) if n else 0.0
    res.probe_gaps = [
        {"from_s": round(a - t0, 3), "to_s": round(b - t0, 3)} for a, b in track.gaps()
    ]
    if applied is None or n == 0:
        res.untagged = n
        return res
    mats, valid = track.at(data.stamps_s - applied)
    res.tagged = int(valid.sum())
    res.untagged = int(n - res.tagged)
    res.untagged_spans = _spans(~valid, data.stamps_s, t0)
    if res.tagged < 2:
        return res
    h, w = data.pixels.shape[1:]
    to_probe = image_to_probe_matrix(w, mm_per_px)
    idx = np.nonzero(valid)[0]
    frames = Frames(
        np.asarray(data.pixels[idx]),
        mats[idx] @ to_probe,
        data.stamps_s[idx] - t0,
        data.source_index[idx],
    )
    out_dir = Path(out_dir)
    case = Case(
        id=_slug(out_dir.name),
        title=title or f"Capture {out_dir.name}",
        body_region="unknown",
        side="none",
        pad=fit_pad_mapping(frames),
        probe=probe_geometry_of(frames),
        structures=[],
        targets=[],
        teaching=_teaching(frames),
        frames=frames,
        preferred_source="frame",
        description=f"Captured from {data.meta.get('video', '?')} with "
        f"{data.meta.get('probe', '?')}: {res.tagged} frames.",
        provenance={
            "importer": "husp.capture",
            "video": data.meta.get("video"),
            "probe": data.meta.get("probe"),
            "region": data.meta.get("region"),
            "mm_per_px": mm_per_px,
            "spacing_from": data.meta.get("spacing_from"),
            "stopped_by": data.meta.get("stopped_by"),
            "video_dropped": data.meta.get("video_dropped", 0),
            "events": [{**e, "t": round(float(e["t"]) - t0, 3)} for e in data.events if "t" in e],
            "capture": res.report(),
        },
    )
    save_case(case, out_dir)
    res.case_dir = out_dir
    res.part_kept = keep_part or res.untagged > 0
    if not res.part_kept:
        shutil.rmtree(data.folder, ignore_errors=True)
    return res


def _slug(name: str) -> str:
    out = "".join(c if c.isalnum() or c in "-_." else "-" for c in name.lower()).strip("-.")
    return out or "capture"


def _teaching(frames: Frames) -> Teaching:
    return Teaching(
        "# Captured scan\n\nA scan recorded with `husp capture` "
        f"({frames.count} frames of {frames.width}×{frames.height} px), tagged with the "
        "probe's pose. It carries no anatomical annotation yet.\n",
        "# Reading the image\n\nThe top of the image is the transducer face; depth grows "
        "downwards. The image shown is the captured frame nearest to your probe pose.\n",
        "# Common mistakes\n\n- Moving off the scanned poses: there the view stops changing.\n",
    )
