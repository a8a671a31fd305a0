"""Video sources: what `--video SOURCE` names, opened, and the frames it gives.

- `/dev/videoN` (or any character device): a capture device (a USB frame grabber on the
  scanner's video output), read as it comes through PyAV (video_av.py).
- a video file (mp4, avi, mkv, ...): decoded with PyAV, played "live" at its frame rate
  on the host clock (video_av.py), so it can be captured together with a live probe.
- a DICOM multi-frame cine (.dcm, or a file that reads as DICOM): its frame times from the
  header, played live the same way (video_dicom.py).
- a folder of stills with a timestamp table (video_stills.py).

Every source runs in its own thread and stamps each frame with the host's monotonic clock
(`time.monotonic()`): a device's as it arrives, a recorded stream's when it is due. A
source that fails to open raises VideoError with a clear message; one that fails mid-way
ends with `state = "lost"` and `detail` saying why.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class VideoError(Exception):
    """A video source that cannot be opened or read (the message says which and why)."""


@dataclass
class VideoFrame:
    pixels: np.ndarray  # (H, W, 3) RGB or (H, W) grey, uint8, the whole screen
    t_host_s: float  # host monotonic clock when it arrived
    index: int  # the source's own frame number (a gap in it = frames the source lost)


class VideoSource:
    """A thread filling a queue with VideoFrames. `frames(timeout)` drains it; `state` is
    'running', then 'ended' (the file is done) or 'lost' (the device went away)."""

    kind = "video"
    QUEUE = 256

    def __init__(self, label: str) -> None:
        self.label = label
        self.live = True  # False: a file played as fast as it decodes, stamped by its times
        self.frame_period_s = 1 / 30
        self.state = "idle"
        self.detail = ""
        self.dropped = 0  # frames the source had but could not deliver in time
        self.delivered = 0
        self._queue: queue.Queue[VideoFrame] = queue.Queue(self.QUEUE)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # the reading loop, in the thread; returns when the source ends or stop is set
    def _run(self) -> None:
        raise NotImplementedError

    def start(self) -> VideoSource:
        self.state = "running"
        self._thread = threading.Thread(target=self._guarded, name=f"video {self.label}")
        self._thread.daemon = True
        self._thread.start()
        return self

    def _guarded(self) -> None:
        try:
            self._run()
            if self.state == "running":
                self.state = "ended"
        except Exception as e:  # a grabber unplugged, a file cut short: keep what came
            self.state = "lost"
            self.detail = f"{type(e).__name__}: {e}"
        finally:
            self._close()

    def _close(self) -> None:
        pass

    def _deliver(self, pixels: np.ndarray, index: int, t_host_s: float | None = None) -> None:
        frame = VideoFrame(pixels, time.monotonic() if t_host_s is None else t_host_s, index)
        try:
            self._queue.put(frame, timeout=0 if self.live else 5.0)
            self.delivered += 1
        except queue.Full:  # the recorder fell behind: as a grabber would, drop it
            self.dropped += 1

    def frames(self, timeout: float) -> list[VideoFrame]:
        """The frames that arrived; waits up to `timeout` s for the first one."""
        out: list[VideoFrame] = []
        try:
            out.append(self._queue.get(timeout=timeout))
            while True:
                out.append(self._queue.get_nowait())
        except queue.Empty:
            pass
        return out

    @property
    def finished(self) -> bool:
        """The source's thread is done (the file ended or failed) and its frames taken; a
        device that is lost and being reopened is not finished."""
        done = self._thread is not None and not self._thread.is_alive()
        return done and self._queue.empty()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)


class PacedPlayer:
    """Plays a recorded stream (a file, a cine, stills) live on the host clock: each frame
    waits until its time (s from the stream's start) has come, and is stamped with that
    host time, as a grabber would deliver it (the decoder's own delays, which a busy
    machine makes uneven, are not the scanner's: a frame decoded late still carries the
    time it was due). A frame more than MAX_LATE_S late is dropped and counted, so that a
    machine that cannot keep up at all catches up.
    Not live: as fast as it decodes, stamped all the same."""

    MAX_LATE_S = 5.0

    def __init__(self, source: VideoSource) -> None:
        self.source = source
        self.start: float | None = None

    def due(self, t_s: float) -> bool:
        """Wait until the frame at `t_s` is due; False when it is too late (dropped) or the
        source was stopped."""
        if self.start is None:
            self.start = time.monotonic() - t_s
        if not self.source.live:
            return not self.source._stop.is_set()
        wait = self.start + t_s - time.monotonic()
        if wait > 0:
            return not self.source._stop.wait(wait)
        if -wait > self.MAX_LATE_S:
            self.source.dropped += 1
            return False
        return not self.source._stop.is_set()

    def stamp(self, t_s: float) -> float:
        """The host time the frame at `t_s` is due."""
        assert self.start is not None
        return self.start + t_s


def open_video(spec: str, live: bool = True) -> VideoSource:
    """The source `--video SPEC` names (not started). `live=False` plays files as fast as
    they decode (stamps still follow their frame times)."""
    from husp.capture.video_av import DeviceSource, FileSource
    from husp.capture.video_dicom import DicomCineSource, is_dicom
    from husp.capture.video_stills import StillsSource

    path = Path(spec)
    if spec.startswith("/dev/"):
        return DeviceSource(spec)
    if not path.exists():
        raise VideoError(f"{spec}: no such file, folder or device")
    if path.is_dir():
        return StillsSource(path, live=live)
    if path.is_char_device():
        return DeviceSource(spec)
    if not path.is_file():
        raise VideoError(f"{spec}: not a file, a folder or a capture device")
    if is_dicom(path):
        return DicomCineSource(path, live=live)
    return FileSource(path, live=live)
