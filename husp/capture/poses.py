"""Pose sources: what `--probe SPEC` names, each in its own thread, stamping every pose with
the host's monotonic clock as it arrives.

- `PORT` (e.g. /dev/ttyACM0): the real probe on its serial line (husp.probe.link: the wire
  decoder, HELLO, drop counters); its ATTITUDE frames give the orientation.
- `virtual`: the real huspd over its chip emulator (husp.probe.virtual), fed a simulator
  motion profile (`--profile`), read on its pseudo-terminal like the real probe;
  `virtual:FILE` feeds it a motion-stream CSV (`husp sim export`).
- `replay:FILE`: a HUSP session recording (the server recorder's JSON lines,
  husp.server.sources.load_recording), played at its recorded pace: pad position and
  orientation.
- `plus:FILE`: a PLUS sequence's transforms (husp.cases.importers.plus_sequence), played at
  its time stamps: the probe's full pose in the sequence's Reference frame.

A probe reports orientation only; the pad position of a probe source is (0, 0) (the
trainee's pad position comes from the optical mouse, which the page integrates). The yaw of
a probe source is taken relative to its first frame, so the capture starts "forward".
A serial source that loses its port (unplugged, the daemon ended) says "lost" and opens it
again every RETRY_S; the recorder marks the time without poses as a gap.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from husp.rotations import euler_zyx_to_matrix, wrap_deg

RETRY_S = 0.25
SILENT_S = 0.5  # a probe that sends nothing for this long is lost
VIRTUAL_RATE_HZ = 100.0  # the virtual probe's loop rate (huspd --rate)


class PoseError(Exception):
    """A pose source that cannot be opened (the message says which and why)."""


@dataclass
class PoseSample:
    t_host_s: float
    probe_to_recording: np.ndarray  # (4, 4) T_R<-b: the probe frame in the recording frame
    t_probe_s: float | None = None  # the probe's own clock (ATTITUDE t_us), when it has one


def pose_matrix(x_mm: float, y_mm: float, roll: float, pitch: float, yaw: float) -> np.ndarray:
    """T_P<-b of a pad pose (husp.cases.geometry.ProbePose.matrix), angles in degrees."""
    t = np.eye(4)
    t[:3, :3] = euler_zyx_to_matrix(roll, pitch, yaw)
    t[:3, 3] = (x_mm, y_mm, 0.0)
    return t


class PoseSource:
    """Collects PoseSamples from its thread; `take()` hands over the new ones. `state`:
    'starting', 'connected', 'lost' (no poses coming, retrying), 'ended' (a recording
    played out) or 'failed'."""

    kind = "pose"

    def __init__(self, label: str) -> None:
        self.label = label
        self.state = "starting"
        self.detail = ""
        self.count = 0
        self.drops = 0  # frames the probe sent that never arrived (wire sequence gaps)
        self._new: list[PoseSample] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.first = threading.Event()  # set at the first pose

    def _run(self) -> None:
        raise NotImplementedError

    def start(self) -> PoseSource:
        self._thread = threading.Thread(target=self._guarded, name=f"poses {self.label}")
        self._thread.daemon = True
        self._thread.start()
        return self

    def _guarded(self) -> None:
        try:
            self._run()
            if self.state not in ("failed", "lost"):
                self.state = "ended"
        except Exception as e:
            self.state = "failed"
            self.detail = f"{type(e).__name__}: {e}"
        finally:
            self._close()

    def _close(self) -> None:
        pass

    def _add(self, t_host_s: float, matrix: np.ndarray, t_probe_s: float | None = None) -> None:
        with self._lock:
            self._new.append(PoseSample(t_host_s, matrix, t_probe_s))
            self.count += 1
        self.first.set()

    def take(self) -> list[PoseSample]:
        with self._lock:
            out, self._new = self._new, []
        return out

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)


class SerialPoses(PoseSource):
    kind = "serial"

    def __init__(self, port: str, baud: int = 115200) -> None:
        super().__init__(f"probe on {port}")
        self.port = port
        self.baud = baud
        self._yaw0: float | None = None
        import serial

        from husp.probe.link import ProbeLink

        self._link = ProbeLink(port, baud)
        try:
            self._link.open()
        except (serial.SerialException, OSError, ValueError) as e:
            raise PoseError(f"{port}: cannot open the probe's serial port ({e})") from e

    def _run(self) -> None:
        import serial

        from husp.probe import wire
        from husp.probe.link import ProbeLink

        link = self._link
        last = time.monotonic()
        while not self._stop.is_set():
            try:
                if link is None:
                    link = ProbeLink(self.port, self.baud).open()
                    self._link = link
                msgs = link.read(timeout=0.05)
            except (serial.SerialException, OSError) as e:
                if link is not None:
                    self.drops += link.stats.dropped
                    link.close()
                    link = None
                if self.state != "lost":
                    self.state, self.detail = "lost", str(e)
                self._stop.wait(RETRY_S)
                continue
            now = time.monotonic()  # one stamp per read: the frames arrived together
            if not msgs and self.state == "connected" and now - last > SILENT_S:
                # a hung-up pty or a stalled USB link may read as silence, not as an error
                self.state, self.detail = "lost", f"no frame for {SILENT_S:g} s"
            for m in msgs:
                last = now
                if isinstance(m, wire.Attitude) and _finite(m.roll, m.pitch, m.yaw):
                    yaw = math.degrees(m.yaw)
                    if self._yaw0 is None:
                        self._yaw0 = yaw
                    self.state, self.detail = "connected", ""
                    matrix = pose_matrix(
                        0.0,
                        0.0,
                        math.degrees(m.roll),
                        math.degrees(m.pitch),
                        float(wrap_deg(yaw - self._yaw0)),
                    )
                    self._add(now, matrix, m.t_us * 1e-6)

    @property
    def link_drops(self) -> int:
        return self.drops + (self._link.stats.dropped if self._link is not None else 0)

    def _close(self) -> None:
        if self._link is not None:
            self._link.close()


def _finite(*xs: float) -> bool:
    return all(math.isfinite(x) for x in xs)


class VirtualPoses(SerialPoses):
    """The virtual probe: huspd over its emulator on a pty, read as the real probe."""

    kind = "virtual"

    def __init__(self, profile: str | None = None, stream: Path | None = None) -> None:
        from husp.probe.virtual import VirtualProbe

        self.probe = VirtualProbe(profile=profile, stream=stream, rate_hz=VIRTUAL_RATE_HZ)
        try:
            self.probe.start()
        except (FileNotFoundError, RuntimeError, OSError, KeyError, ValueError) as e:
            self.probe.stop()
            raise PoseError(f"virtual probe: {e}") from e
        try:
            super().__init__(self.probe.port)
        except PoseError:
            self.probe.stop()
            raise
        what = profile or (stream.name if stream else "still")
        self.label = f"virtual probe ({what}) on {self.probe.port}"

    def _close(self) -> None:
        super()._close()
        self.probe.stop()


class RecordedPoses(PoseSource):
    """Poses from a file, played at their time stamps on the host clock (once), each
    stamped with the host time it was due (as a recorded video's frames are)."""

    def __init__(self, label: str, times_s: np.ndarray, matrices: np.ndarray) -> None:
        super().__init__(label)
        self.times_s = np.asarray(times_s, dtype=float) - float(times_s[0])
        self.matrices = matrices

    def _run(self) -> None:
        start = time.monotonic()
        self.state = "connected"
        for t, m in zip(self.times_s, self.matrices, strict=True):
            wait = start + t - time.monotonic()
            if wait > 0 and self._stop.wait(wait):
                return
            self._add(start + t, m)  # when it was due: a busy host's late wake-up is not the pose's
        self.detail = f"{len(self.times_s)} poses played"


def replay_poses(path: Path) -> RecordedPoses:
    from husp.server.sources import load_recording

    try:
        rows, note = load_recording(path)
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise PoseError(str(e)) from e
    times = np.array([r["t_s"] for r in rows])
    mats = np.stack(
        [
            pose_matrix(r["x_mm"], r["y_mm"], r["roll_deg"], r["pitch_deg"], r["yaw_deg"])
            for r in rows
        ]
    )
    src = RecordedPoses(f"replay {Path(path).name}", times, mats)
    src.kind = "replay"
    src.detail = note
    return src


def plus_poses(path: Path) -> RecordedPoses:
    """The probe poses of a PLUS sequence (its images' placement, the contact point at the
    top-centre pixel), in its Reference frame, at its frames' time stamps."""
    from husp.cases.errors import CaseError
    from husp.cases.geometry import frame_probe_poses
    from husp.cases.importers.plus_sequence import import_plus_sequence

    try:
        frames, _rep, _seq, _cfg = import_plus_sequence(path, progress=False)
    except (CaseError, OSError, ValueError) as e:
        raise PoseError(f"{path}: cannot read the PLUS sequence's transforms ({e})") from e
    pos, rot = frame_probe_poses(frames.image_to_recording, frames.width)
    mats = np.tile(np.eye(4), (len(pos), 1, 1))
    mats[:, :3, :3] = rot
    mats[:, :3, 3] = pos
    times = frames.timestamps_s if frames.timestamps_s is not None else np.arange(len(pos)) / 30
    src = RecordedPoses(f"PLUS {Path(path).name}", times, mats)
    src.kind = "plus"
    return src


def open_poses(spec: str, profile: str | None = None) -> PoseSource:
    """The source `--probe SPEC` names (not started)."""
    if spec == "virtual":
        return VirtualPoses(profile=profile)
    if spec.startswith("virtual:"):  # a motion-stream CSV (husp sim export) for huspd
        stream = Path(spec[len("virtual:") :])
        if not stream.is_file():
            raise PoseError(f"{stream}: no such motion-stream file")
        return VirtualPoses(stream=stream)
    if spec.startswith("replay:"):
        return replay_poses(Path(spec[len("replay:") :]))
    if spec.startswith("plus:"):
        return plus_poses(Path(spec[len("plus:") :]))
    if not Path(spec).exists():
        raise PoseError(
            f"{spec}: no such serial port (give PORT, virtual, replay:FILE or plus:FILE)"
        )
    return SerialPoses(spec)
