"""Capture devices and video files through PyAV (FFmpeg's demuxers and decoders).

A device (`/dev/videoN`, Video4Linux2) gives frames as the grabber delivers them; a file is
decoded and paced at its own frame times on the host clock (video.PacedPlayer)."""

from __future__ import annotations

import contextlib
import os
from fractions import Fraction
from pathlib import Path

from husp.capture.video import PacedPlayer, VideoError, VideoSource


def _av():
    try:
        import av
    except ImportError as e:  # pragma: no cover - av is a dependency
        raise VideoError("PyAV (the `av` package) is not installed: pip install av") from e
    return av


def _rate(stream) -> float:
    for r in (stream.average_rate, stream.base_rate, getattr(stream, "guessed_rate", None)):
        if r:
            rate = float(Fraction(r))
            if 0 < rate <= 1000:
                return rate
    return 30.0


class DeviceSource(VideoSource):
    """A capture device. When it fails mid-way (the grabber unplugged, its USB link reset)
    the state is 'lost' and it is opened again every RETRY_S until it is back or the
    capture stops; the frame numbers go on from where they were."""

    kind = "device"
    RETRY_S = 0.5

    def __init__(self, device: str) -> None:
        super().__init__(device)
        self.device = device
        if not os.path.exists(device):
            raise VideoError(
                f"{device}: no such capture device (is the frame grabber plugged in? "
                "`ls /dev/video*` lists the ones there are)"
            )
        self._open()
        self.frame_period_s = 1.0 / _rate(self._stream)

    def _open(self) -> None:
        av = _av()
        try:
            self._container = av.open(self.device, format="v4l2")
            self._stream = self._container.streams.video[0]
        except (av.FFmpegError, OSError, IndexError, ValueError) as e:
            raise VideoError(f"{self.device}: cannot open it as a capture device ({e})") from e

    def _run(self) -> None:
        av = _av()
        n = 0
        while not self._stop.is_set():
            try:
                for frame in self._container.decode(self._stream):
                    if self._stop.is_set():
                        return
                    self.state = "running"
                    self._deliver(frame.to_ndarray(format="rgb24"), n)
                    n += 1
                return  # the device ended its stream
            except (av.FFmpegError, OSError) as e:
                self.state, self.detail = "lost", f"{type(e).__name__}: {e}"
                self._close()
            while not self._stop.wait(self.RETRY_S):
                try:
                    self._open()
                    break
                except VideoError:
                    continue

    def _close(self) -> None:
        with contextlib.suppress(Exception):
            self._container.close()


class FileSource(VideoSource):
    kind = "file"

    def __init__(self, path: Path, live: bool = True) -> None:
        super().__init__(str(path))
        self.live = live
        av = _av()
        try:
            self._container = av.open(str(path))
            self._stream = self._container.streams.video[0]
        except (av.FFmpegError, OSError, UnicodeDecodeError, ValueError) as e:
            raise VideoError(f"{path}: cannot read it as a video file ({e})") from e
        except IndexError as e:
            self._container.close()
            raise VideoError(f"{path}: holds no video stream") from e
        self.frame_period_s = 1.0 / _rate(self._stream)

    def _run(self) -> None:
        player = PacedPlayer(self)
        base = None
        for n, frame in enumerate(self._container.decode(self._stream)):
            t = float(frame.time) if frame.time is not None else n * self.frame_period_s
            base = t if base is None else base
            if not player.due(t - base):
                if self._stop.is_set():
                    return
                continue
            self._deliver(frame.to_ndarray(format="rgb24"), n, player.stamp(t - base))

    def _close(self) -> None:
        self._container.close()
