"""End to end through a REAL pseudo-terminal: huspd with the chip emulator fed by a motion
stream -> pty -> pyserial -> husp.probe.wire. HELLO recognised, ATTITUDE following the
stream's truth, contiguous sequence numbers, no CRC errors; commands (raw mode, HELLO on
request, garbage before them); garbage injected into the probe->host line resynchronised
and counted; live input; SIGTERM exits 0."""

from __future__ import annotations

import math
import os
import pty
import signal
import threading
import time
import tty

import numpy as np
import pytest

from husp.probe import wire
from husp.probe.link import ProbeLink
from husp.probe.virtual import VirtualProbe, huspd_path
from husp.rotations import dcm_nb, wrap_rad
from husp.sim.earth import SALAMANCA
from husp.sim.stream import export_stream
from tests.conftest import require_huspd

G = SALAMANCA.gravity
FIELD_NED = SALAMANCA.field_ned  # the filter's default reference field is this one


@pytest.fixture(scope="module", autouse=True)
def _need_huspd():
    require_huspd()


def _truth_at(stream: np.ndarray, t: float) -> np.ndarray:
    """The stream's true Euler angles (rad) at time t (yaw interpolated unwrapped)."""
    ang = np.unwrap(np.radians(stream[:, 10:13]), axis=0)
    return np.array([np.interp(t, stream[:, 0], ang[:, i]) for i in range(3)])


class _Relay(threading.Thread):
    """Copies the probe's pty to a second pty pair, inserting garbage every `every` bytes:
    damage on the line between the probe and pyserial."""

    def __init__(self, port: str, every: int = 1500, garbage: bytes = b"\x13\x37\x00\xff"):
        super().__init__(daemon=True)
        self.src = os.open(port, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.src)
        self.master, slave = pty.openpty()
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self.slave = slave
        self.every, self.garbage = every, garbage
        self.injected = 0
        self.running = True

    def run(self):
        count = 0
        while self.running:
            try:
                data = os.read(self.src, 4096)
            except OSError:
                return
            for i in range(0, len(data), 64):
                chunk = data[i : i + 64]
                count += len(chunk)
                if count >= self.every:
                    count = 0
                    # Garbage in the middle of the byte stream (usually inside a frame).
                    chunk = chunk[:10] + self.garbage + chunk[10:]
                    self.injected += 1
                os.write(self.master, chunk)

    def close(self):
        self.running = False
        for fd in (self.src, self.master, self.slave):
            os.close(fd)


@pytest.fixture(scope="module")
def stream_file(tmp_path_factory):
    """The simulator's freehand scan (slide, fan, rock, rotate), ideal sensor values."""
    path = tmp_path_factory.mktemp("stream") / "scan.csv"
    export_stream("scan", 200.0, path, ideal=True, duration=12.0)
    return path


def test_end_to_end_attitude_through_a_pty(stream_file, capsys):
    stream = np.loadtxt(stream_file, delimiter=",", skiprows=1)
    errs = []
    with VirtualProbe(stream=stream_file, rate_hz=30) as probe:
        assert probe.port.startswith("/dev/pts/")
        with ProbeLink(probe.port, flush=False) as link:
            msgs = link.read_for(5.0)
            probe.process.send_signal(signal.SIGTERM)
            msgs += link.read_for(3.0)  # until huspd closes the pty: its last STATUS
            assert link.hung_up
            code = probe.stop()
    assert code == 0  # SIGTERM: clean exit
    hellos = [m for m in msgs if isinstance(m, wire.Hello)]
    assert hellos and hellos[0].serial == "husp-virtual"
    assert hellos[0].protocol_version == wire.PROTOCOL_VERSION
    assert hellos[0].sample_rate_hz == 30.0
    assert hellos[0].capabilities & wire.Capability.EMULATOR
    assert hellos[0].capabilities & wire.Capability.GYRO_BIAS3  # 3-axis bias in ATTITUDE
    att = [m for m in msgs if isinstance(m, wire.Attitude)]
    assert len(att) > 100
    seqs = [m.seq for m in msgs]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # contiguous, nothing lost
    s = link.stats
    assert s.dropped == 0 and s.crc_errors == 0 and s.decoder.bytes_dropped == 0
    # The attitude follows the motion (after the filter's first second).
    for m in att:
        t = m.t_us / 1e6
        if t < 1.0:
            continue
        truth = _truth_at(stream, t)
        err = np.degrees(
            [wrap_rad(v - w) for v, w in zip((m.roll, m.pitch, m.yaw), truth, strict=True)]
        )
        errs.append(np.abs(err))
    errs = np.array(errs)
    final = next(m for m in reversed(msgs) if isinstance(m, wire.StatusReport))
    with capsys.disabled():
        print(
            f"\nend-to-end pty: probe sent {final.frames_sent} frames ({seqs[0]} before the "
            f"host opened the port, {final.tx_dropped} dropped at its buffer), host "
            f"received {s.frames}, dropped {s.dropped}, CRC "
            f"errors {s.crc_errors}; {len(att)} ATTITUDE, max |error| roll/pitch/yaw "
            f"{errs.max(axis=0).round(2)} deg, overruns {final.overruns}"
        )
    assert final.frames_sent == seqs[-1] + 1  # the probe's count matches what arrived
    # Frames sent before pyserial opened the port were discarded by its open().
    assert s.frames == final.frames_sent - seqs[0] and final.tx_dropped == 0
    assert errs[:, :2].max() < 2.0 and errs[:, 2].max() < 4.0


def test_commands_and_host_side_garbage(stream_file):
    with VirtualProbe(stream=stream_file) as probe, ProbeLink(probe.port) as link:
        assert link.wait_for(wire.Attitude) is not None
        # Garbage first, then a command: the probe's decoder resynchronises.
        link.write_raw(b"\x01\x02\x03garbage\xff\xfe\x00")
        link.set_mode(wire.Mode.RAW)
        hello = link.wait_for(wire.Hello, 5, where=lambda m: m.mode == wire.Mode.RAW)
        assert hello is not None
        raw = link.wait_for(wire.RawSample, timeout=5)
        assert raw is not None and abs(np.linalg.norm(raw.acc) - G) < 0.05
        link.command(wire.CommandCode.REQUEST_STATUS)
        # Commands: REQUEST_HELLO (sent by open()), SET_MODE, REQUEST_STATUS.
        st = link.wait_for(wire.StatusReport, 5, where=lambda m: m.commands >= 3)
        assert st is not None and st.rx_errors >= 1
        assert st.status & wire.Status.RAW_MODE
        link.command(wire.CommandCode.REQUEST_CALIBRATION)
        cal = link.wait_for(wire.Calibration, timeout=5)
        assert cal is not None and cal.parts == 0  # uncalibrated virtual probe
        assert probe.stop() == 0


def test_garbage_on_the_probe_line_is_resynchronised(stream_file):
    with VirtualProbe(stream=stream_file) as probe:
        relay = _Relay(probe.port)
        relay.start()
        try:
            with ProbeLink(relay.port, flush=False) as link:
                msgs = link.read_for(3.0)
        finally:
            probe.stop()
            relay.close()
    s = link.stats
    assert relay.injected >= 2
    damage = s.decoder.crc_errors + s.decoder.cobs_errors + s.decoder.malformed
    assert damage >= relay.injected  # every injection damaged at least one frame ...
    assert s.decoder.bytes_dropped > 0
    assert s.dropped <= 2 * relay.injected  # ... and at most the frame it hit and the next
    assert sum(isinstance(m, wire.Attitude) for m in msgs) > 45  # the rest came through


def test_live_input_drives_the_probe():
    with VirtualProbe(live=True) as probe, ProbeLink(probe.port) as link:
        yaw = math.radians(45)
        E = dcm_nb(np.array([0.0, 0.0, yaw]))
        end = time.monotonic() + 3.0
        t = 0.0
        while time.monotonic() < end:
            probe.feed_pose(t, (0, 0, 0), E @ [0, 0, -G], E @ FIELD_NED, (0, 0, yaw))
            link.read(timeout=0.01)
            t += 0.01
        att = link.wait_for(wire.Attitude, timeout=2)
        assert att is not None
        assert abs(math.degrees(wrap_rad(att.yaw - yaw))) < 3.0
        assert probe.stop() == 0


def test_bad_stream_path_fails_clearly(tmp_path):
    probe = VirtualProbe(stream=tmp_path / "missing.csv", log_level="error")
    with pytest.raises(RuntimeError, match="did not start"):
        probe.start()


def test_cli_prints_the_port_first_and_stops_on_sigterm():
    import subprocess
    import sys

    cli = subprocess.Popen(
        [sys.executable, "-m", "husp.cli", "probe", "virtual", "--profile", "static"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        port = cli.stdout.readline().strip()
        assert port.startswith("/dev/pts/")
        with ProbeLink(port) as link:
            hello = link.wait_for(wire.Hello, timeout=5)
            att = link.wait_for(wire.Attitude, timeout=5)
        assert hello is not None and hello.serial == "husp-virtual"
        assert att is not None and abs(att.roll) < 0.05 and abs(att.pitch) < 0.05
    finally:
        cli.send_signal(signal.SIGTERM)
        code = cli.wait(10)
    assert code == 0, cli.stderr.read()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_cleanly_with_a_last_status(tmp_path, sig):
    import subprocess

    out = tmp_path / "frames.bin"
    p = subprocess.Popen(
        [str(huspd_path()), "--emulator", "--no-calib", "--output", str(out)],
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(0.7)
    p.send_signal(sig)
    assert p.wait(5) == 0
    assert "signal received" in p.stderr.read()
    msgs = wire.Decoder().feed(out.read_bytes())
    assert isinstance(msgs[0], wire.Hello) and isinstance(msgs[-1], wire.StatusReport)
    assert msgs[-1].frames_sent == len(msgs)  # flushed: everything it counted is in the file


def test_serial_device_going_away_does_not_stop_the_daemon():
    """huspd on a tty (a pty slave standing in for the USB serial port): frames arrive
    decoded; when the other end disappears huspd logs it, keeps running, exits 0."""
    import subprocess

    master, slave = pty.openpty()
    path = os.ttyname(slave)
    p = subprocess.Popen(
        [str(huspd_path()), "--emulator", "--no-calib", "--output", path, "--baud", "460800"],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # Our slave handle stays open until the end: without any open slave, reading the
        # master fails (EIO) before huspd has opened the device.
        os.set_blocking(master, False)
        data = b""
        end = time.monotonic() + 5
        while time.monotonic() < end and data.count(b"\0") < 20:
            try:
                data += os.read(master, 4096)
            except BlockingIOError:
                time.sleep(0.01)
        msgs = wire.Decoder().feed(data)
        assert any(isinstance(m, wire.Attitude) for m in msgs)
        os.close(master)  # the host side goes away: writes now fail with EIO
        os.close(slave)
        time.sleep(1.0)
        assert p.poll() is None  # still running
    finally:
        p.send_signal(signal.SIGTERM)
        code = p.wait(5)
    err = p.stderr.read()
    assert code == 0, err
    assert "serial" in err and "unplugged" in err


def test_record_raw_samples_to_csv(tmp_path):
    from husp.cli import main

    out = tmp_path / "raw.csv"
    with VirtualProbe() as probe:
        assert main(["probe", "record", probe.port, "--out", str(out), "--seconds", "1.5"]) == 0
        with ProbeLink(probe.port) as link:  # put back in attitude mode
            assert link.wait_for(wire.Attitude, timeout=5) is not None
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert out.read_text().splitlines()[0].startswith("t_s,gx,gy,gz,ax,ay,az,mx,my,mz")
    assert len(data) >= 20
    assert np.allclose(data[:, 4:7].mean(axis=0), [0, 0, -9.80665], atol=0.02)  # level
    assert np.all(np.diff(data[:, -1]) >= 1)  # sequence numbers increase


def _occupant(kind: str, path, tmp_path):
    """Something at the --link path that must survive: returns a check that it is intact."""
    if kind == "file":
        path.write_text("precious")
        return lambda: path.read_text() == "precious"
    if kind == "directory":
        path.mkdir()
        (path / "inside").write_text("x")
        return lambda: (path / "inside").read_text() == "x"
    target = tmp_path / "data.txt"
    target.write_text("precious")
    path.symlink_to(target)
    return lambda: os.readlink(path) == str(target) and target.read_text() == "precious"


@pytest.mark.parametrize("kind", ["file", "directory", "link-to-a-file"])
def test_pty_link_never_replaces_other_files(tmp_path, kind):
    import subprocess
    import sys

    at = tmp_path / "probe"
    intact = _occupant(kind, at, tmp_path)
    # huspd itself: refuses with a clear error, exit status 2, PATH untouched.
    p = subprocess.run(
        [str(huspd_path()), "--emulator", "--no-calib", "--pty", "--pty-link", str(at)]
        + ["--duration", "1"],
        capture_output=True,
        text=True,
        timeout=10,
    )
    assert p.returncode == 2 and "not replaced" in p.stderr, p.stderr
    assert intact()
    # The Python virtual probe and `husp probe virtual --link`: the same rule.
    with pytest.raises(RuntimeError, match="not replaced"):
        VirtualProbe(pty_link=at).start()
    assert intact()
    cli = subprocess.run(
        [sys.executable, "-m", "husp.cli", "probe", "virtual", "--link", str(at)],
        capture_output=True,
        text=True,
        timeout=20,
    )
    assert cli.returncode == 2 and "not replaced" in cli.stderr, cli.stderr
    assert intact()


def test_pty_link_replaces_a_stale_pty_link(tmp_path):
    at = tmp_path / "probe"
    at.symlink_to("/dev/pts/99999")  # left by an earlier run that was killed
    with VirtualProbe(pty_link=at) as probe:
        assert os.readlink(at) == probe.port
        with ProbeLink(str(at)) as link:
            assert link.wait_for(wire.Hello, timeout=5) is not None
        assert probe.stop() == 0
    assert not os.path.lexists(at)  # our link, removed at exit
    assert [p.name for p in tmp_path.iterdir()] == []  # no temporary link left behind
