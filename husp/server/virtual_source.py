"""The virtual probe as a pose source: the real firmware daemon (husp.probe.virtual's
VirtualProbe: `huspd --emulator`, the MPU-9150/AK8975 register emulator + the C dual EKF)
writing wire frames to a pseudo-terminal, which the server opens exactly like a USB serial
port.

The daemon's sensor input is the simulator's live motion stream (husp.sim.stream.live_lines)
on its stdin: the orientation the page asks for (keys, drag) becomes gyro, accelerometer and
magnetometer lines at 200 Hz, so what comes back is what the firmware fused from them. With
`motion=FILE` the daemon plays a recorded motion-stream CSV instead.

If the daemon ends (killed, crashed: the virtual probe's "unplug") the source shows
"disconnected" and starts a new one after RESTART_S: the re-plug.
"""

import asyncio
import logging
import math
import threading

from husp.server.serial_source import SerialProbeSource
from husp.sim.stream import live_lines  # here, not in the feeder: importing takes a second

log = logging.getLogger("husp.server.virtual")

RESTART_S = 3.0  # the virtual probe's "re-plug" after it ended: long enough to see
STREAM_RATE_HZ = 200.0
# The page's keys ask for a new orientation at once; a hand turns a probe smoothly and at a
# finite rate. The virtual probe follows the request like a hand would: a critically damped
# second-order follower (natural frequency HAND_HZ) with its rate capped well inside the
# MPU-9150's +-250 deg/s gyro range. A jump would saturate the gyro and change the rate
# between the daemon's reads, which no real probe does.
HAND_HZ = 1.5
MAX_TURN_RATE_DEG_S = 150.0


class VirtualProbeSource(SerialProbeSource):
    kind = "virtual"
    manual_orientation = True  # the page's keys move the virtual probe

    def __init__(self, slot, rate_hz: float = 30.0, motion: str | None = None) -> None:
        super().__init__(slot, port=None)
        self.rate_hz = float(rate_hz)
        self.motion = motion
        self.probe = None  # husp.probe.virtual.VirtualProbe while one runs
        self.restarts = 0
        self.state = "starting"
        # the orientation asked for (rad), read by the stream thread
        self._euler = (0.0, 0.0, 0.0)
        self._lock = threading.Lock()
        self._closed = False  # set by close(); a daemon started after it is stopped at once

    @property
    def label(self) -> str:
        return f"virtual probe ({self.rate_hz:g} Hz)"

    def status(self) -> dict:
        st = super().status()
        p = self.probe
        st["pid"] = p.process.pid if p is not None and p.running else None
        st["restarts"] = self.restarts
        return st

    def orient(self, roll_deg: float, pitch_deg: float, yaw_deg: float) -> None:
        with self._lock:
            self._euler = (math.radians(roll_deg), math.radians(pitch_deg), math.radians(yaw_deg))

    def _feed(self, probe) -> None:
        """Live motion lines into the daemon's stdin until it goes away."""
        # the daemon's probe starts level, pointing north; the page may already have asked
        # for another orientation by the time this thread runs: turn to it, don't jump
        current = [0.0, 0.0, 0.0]
        rate = [0.0, 0.0, 0.0]
        last_t = 0.0
        w = 2 * math.pi * HAND_HZ
        max_rate = math.radians(MAX_TURN_RATE_DEG_S)

        def pose(t: float):
            nonlocal last_t
            with self._lock:
                target = list(self._euler)
            dt = max(t - last_t, 0.0)
            for i in range(3):
                d = target[i] - current[i]
                if i == 2:  # yaw wraps: turn the short way
                    d = (d + math.pi) % (2 * math.pi) - math.pi
                rate[i] += (w * w * d - 2 * w * rate[i]) * dt
                rate[i] = max(-max_rate, min(max_rate, rate[i]))
                current[i] += rate[i] * dt
            current[2] = (current[2] + math.pi) % (2 * math.pi) - math.pi
            last_t = t
            return list(current), [0.0, 0.0, 0.0]

        try:
            for line in live_lines(pose, STREAM_RATE_HZ):
                if not probe.running:
                    return
                probe.feed(line)
        except (BrokenPipeError, OSError, ValueError, RuntimeError):
            return

    def _start(self):
        from husp.probe.virtual import VirtualProbe

        if self.motion is not None:
            probe = VirtualProbe(stream=self.motion, rate_hz=self.rate_hz)
        else:
            probe = VirtualProbe(live=True, rate_hz=self.rate_hz)
        probe.extra_args = ("--hello-interval", "2")
        probe.start()
        # (in an executor thread) the source may have been closed while huspd started — a
        # page switched source again: then this daemon is nobody's, stop it here
        with self._lock:
            orphan = self._closed
            if not orphan:
                self.probe = probe
        if orphan:
            probe.stop()
            raise RuntimeError("the virtual probe source was closed while huspd started")
        return probe

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            try:
                probe = await loop.run_in_executor(None, self._start)
            except (OSError, RuntimeError) as e:
                if self._closed:
                    return
                self.state, self.detail = "failed", str(e)
                log.error("virtual probe cannot start: %s", e)
                await asyncio.sleep(RESTART_S * 2)
                continue
            if self.motion is None:
                threading.Thread(target=self._feed, args=(probe,), daemon=True).start()
            log.info("virtual probe pid %d on %s at %g Hz", probe.process.pid, probe.port,
                     self.rate_hz)  # fmt: skip
            self.port = probe.port
            await self._session(probe.port)
            code = probe.process.poll()
            self.state = "disconnected"
            self.detail = "virtual probe ended" + (f" (exit {code})" if code is not None else "")
            await loop.run_in_executor(None, probe.stop)
            self.port = None
            await asyncio.sleep(RESTART_S)
            self.restarts += 1

    async def close(self) -> None:
        await super().close()
        with self._lock:
            self._closed = True
            probe, self.probe = self.probe, None
        if probe is not None:
            await asyncio.get_running_loop().run_in_executor(None, probe.stop)
