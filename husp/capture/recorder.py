"""The recorder loop: both streams into the part folder as they arrive, with progress.

The pose source starts first and the video once the first pose is in (a live file then
starts with the probe). Each video frame is cropped to the screen region, its overlays
masked, and appended with its host-clock stamp; each pose is appended with its own. The
loop prints progress (frames, rate, dropped frames, probe state) and notes in the part
folder's events when a source goes away or comes back. It ends when the video ends or is
lost, after `--duration`, or on Ctrl+C (KeyboardInterrupt): everything written stays.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from dataclasses import dataclass, field
from typing import TextIO

import numpy as np

from husp.capture.part import PartWriter
from husp.capture.poses import PoseSource
from husp.capture.screen import Region, find_region, grey, overlay_mask
from husp.capture.video import VideoSource

FIRST_POSE_TIMEOUT_S = 10.0
PROGRESS_EVERY_S = 1.0
REGION_FRAMES_S = 1.5  # the image region is found on the frames of the first 1.5 s


class CaptureError(Exception):
    pass


@dataclass
class RecordResult:
    frames: int = 0
    poses: int = 0
    dropped: int = 0
    stopped_by: str = ""  # 'video ended', 'video lost', 'duration', 'Ctrl+C'
    events: list[str] = field(default_factory=list)


class Rate:
    """Frames per second over the last few seconds."""

    def __init__(self, window_s: float = 3.0) -> None:
        self.window_s = window_s
        self.times: deque[float] = deque()

    def tick(self, t: float) -> None:
        self.times.append(t)
        while self.times and self.times[0] < t - self.window_s:
            self.times.popleft()

    def value(self) -> float:
        if len(self.times) < 2:
            return 0.0
        return (len(self.times) - 1) / max(self.times[-1] - self.times[0], 1e-9)


def record(
    video: VideoSource,
    poses: PoseSource,
    part: PartWriter,
    region: Region | None = None,
    duration_s: float | None = None,
    out: TextIO | None = None,
) -> RecordResult:
    out = out or sys.stderr
    res = RecordResult()
    rate = Rate()
    poses.start()
    end = time.monotonic() + FIRST_POSE_TIMEOUT_S
    try:
        while not poses.first.wait(0.1) and time.monotonic() < end and poses.state != "failed":
            pass
    except KeyboardInterrupt:  # Ctrl+C before anything came: nothing to keep
        poses.first.clear()
        res.stopped_by = "Ctrl+C"
    if not poses.first.is_set():
        poses.stop()
        video.stop()
        part.close()
        if res.stopped_by:
            raise CaptureError("stopped (Ctrl+C) before the first pose: nothing recorded")
        detail = poses.detail or "nothing arrived"
        raise CaptureError(
            f"{poses.label}: no pose within {FIRST_POSE_TIMEOUT_S:g} s ({detail}); "
            "is the probe connected and running?"
        )
    video.start()
    t_start = time.monotonic()
    mask: np.ndarray | None = None
    first: list = []  # the frames before the region is known
    probe_state = poses.state
    video_state = video.state
    next_progress = t_start + PROGRESS_EVERY_S
    try:
        while True:
            for frame in video.frames(timeout=0.05):
                rate.tick(frame.t_host_s)
                if mask is None:  # the screen region is found on the first frames
                    first.append(frame)
                    span = frame.t_host_s - first[0].t_host_s
                    if region is None and span < REGION_FRAMES_S and not video.finished:
                        continue
                    region, mask = _setup_screen([f.pixels for f in first], region, part)
                    out.write(f"capture: image region {region.as_text()} on the screen\n")
                res.frames += _write(part, first or [frame], region, mask)
                first = []
            for s in poses.take():
                part.pose(s)
                res.poses += 1
            now = time.monotonic()
            if video.state != video_state and "lost" in (video.state, video_state):
                what = "video lost" if video.state == "lost" else "video back"
                part.event(now, what, video.detail)
                res.events.append(f"{what} at {now - t_start:.1f} s {video.detail}".strip())
                out.write(f"\ncapture: {res.events[-1]}\n")
                video_state = video.state
            if poses.state != probe_state:
                what = f"probe {poses.state}"
                part.event(now, what, poses.detail)
                res.events.append(f"{what} at {now - t_start:.1f} s {poses.detail}".strip())
                out.write(f"\ncapture: {res.events[-1]}\n")
                probe_state = poses.state
            if now >= next_progress:
                part.flush()
                _progress(out, res, rate, video, poses)
                next_progress = now + PROGRESS_EVERY_S
            if video.finished:
                res.stopped_by = f"video {video.state}"
                if video.state == "lost" and video_state != "lost":  # not noted yet
                    part.event(now, "video lost", video.detail)
                    res.events.append(f"video lost at {now - t_start:.1f} s: {video.detail}")
                break
            if duration_s is not None and now - t_start >= duration_s:
                res.stopped_by = "duration"
                break
    except KeyboardInterrupt:
        res.stopped_by = "Ctrl+C"
    finally:
        video.stop()
        poses.stop()
        # the frames that arrived but were not written yet (a stop, or a busy host) count
        left = video.frames(timeout=0.0) if mask is not None or first else []
        if mask is None and (first or left):  # stopped before the region was found
            first += left
            region, mask = _setup_screen([f.pixels for f in first], region, part)
            res.frames += _write(part, first, region, mask)
        elif left:
            res.frames += _write(part, left, region, mask)
        for s in poses.take():
            part.pose(s)
            res.poses += 1
        res.dropped = video.dropped
        part.event(time.monotonic(), "stopped", res.stopped_by)
        part.update_meta(
            stopped_by=res.stopped_by,
            video_dropped=video.dropped,
            probe_drops=getattr(poses, "link_drops", 0),
        )
        part.close()
        _progress(out, res, rate, video, poses)
        out.write(f"\ncapture: stopped ({res.stopped_by or 'error'})\n")
    return res


def _write(part: PartWriter, frames: list, region: Region, mask: np.ndarray) -> int:
    for f in frames:
        crop = grey(region.crop(f.pixels))
        if mask.any():
            crop = np.where(mask, 0, crop).astype(np.uint8)
        part.frame(crop, f.t_host_s, f.index)
    return len(frames)


def _setup_screen(
    screens: list[np.ndarray], region: Region | None, part: PartWriter
) -> tuple[Region, np.ndarray]:
    h, w = screens[0].shape[:2]
    if region is None:
        region = find_region(screens)
    region.check_inside(w, h)
    mask = overlay_mask(region.crop(screens[0]))
    part.update_meta(
        screen_shape=[h, w],
        region=[region.x, region.y, region.w, region.h],
        frame_shape=[region.h, region.w],
        masked_pixels=int(mask.sum()),
    )
    np.save(part.folder / "mask.npy", mask)
    return region, mask


def _progress(out: TextIO, res: RecordResult, rate: Rate, video, poses) -> None:
    line = (
        f"frames {res.frames}  {rate.value():5.1f} fps  dropped {video.dropped}  "
        f"poses {res.poses}  probe {poses.state}"
    )
    if out.isatty():
        out.write("\r" + line + "   ")
    else:
        out.write(line + "\n")
    out.flush()
