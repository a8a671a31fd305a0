"""huspd as a subprocess against hostile inputs, on real endless sources: a motion stream
from /dev/urandom, /dev/zero, a FIFO fed garbage without end, a FIFO whose writer never
writes, a line that never ends, and a flood of valid lines. In every case --duration and
SIGTERM stop it promptly and the loop keeps producing frames on schedule. A FIFO as the
calibration file is refused without blocking. A SIGHUP with a corrupt (or vanished)
calibration file keeps the calibration in use: CALIBRATED stays set, CALIB_REJECTED is
set at once, a later good file clears it."""

from __future__ import annotations

import os
import signal
import subprocess
import time
import zlib
from contextlib import contextmanager
from pathlib import Path

import pytest

from husp.probe import wire
from husp.probe.virtual import huspd_path
from husp.sim.stream import HEADER
from tests.conftest import require_huspd

STOP_BOUND_S = 3.0  # generous: guards a hang or a spin, not a speed
RATE_HZ = 50


@pytest.fixture(scope="module", autouse=True)
def _need_huspd():
    require_huspd()


_VALID_LINE = "0.0,0,0,0,0,0,-9.80665,25.483,0,37.297,0,0,0"

# FIFO writers: shell commands whose output goes into the FIFO (real processes, so a
# flood outpaces huspd's reading and the FIFO is never empty).
SOURCES = {
    "urandom": "/dev/urandom",
    "zero": "/dev/zero",
    "fifo-garbage": "exec cat /dev/urandom",
    "fifo-silent": "exec sleep 60",  # a writer that holds the FIFO open and never writes
    "fifo-endless-line": "yes 1111111111111111 | tr -d '\\n'",  # never a newline
    "fifo-valid-flood": f"echo {HEADER}; exec yes {_VALID_LINE}",
}


@contextmanager
def _source(kind: str, tmp_path: Path):
    src = SOURCES[kind]
    if src.startswith("/dev/"):
        yield src
        return
    fifo = tmp_path / "motion.fifo"
    os.mkfifo(fifo)
    # The shell's redirection blocks until huspd opens the FIFO for reading.
    writer = subprocess.Popen(["sh", "-c", f"{src} > '{fifo}'"], start_new_session=True)
    try:
        yield str(fifo)
    finally:
        os.killpg(writer.pid, signal.SIGKILL)
        writer.wait(5)


def _start(tmp_path: Path, *args: str) -> tuple[subprocess.Popen, Path, Path]:
    out, log = tmp_path / "frames.bin", tmp_path / "huspd.log"
    with open(log, "w") as err:
        p = subprocess.Popen(
            [str(huspd_path()), "--emulator", "--output", str(out), "--rate", str(RATE_HZ)]
            + ["--log-level", "warning", *args],
            stdin=subprocess.DEVNULL,
            stderr=err,
        )
    return p, out, log


def _wait(p: subprocess.Popen, bound: float) -> int | None:
    try:
        return p.wait(bound)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
        return None


def _frames(out: Path) -> list[wire.Message]:
    return wire.Decoder().feed(out.read_bytes()) if out.exists() else []


def _wait_for_frames(out: Path, what, count: int = 1, timeout: float = 5.0) -> list:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        msgs = _frames(out)
        if sum(isinstance(m, what) for m in msgs) >= count:
            return msgs
        time.sleep(0.05)
    return _frames(out)


@pytest.mark.parametrize("kind", list(SOURCES))
def test_duration_ends_any_stream(kind, tmp_path):
    with _source(kind, tmp_path) as path:
        p, out, log = _start(tmp_path, "--no-calib", "--stream", path, "--duration", "1.5")
        code = _wait(p, 1.5 + STOP_BOUND_S)
    assert code == 0, f"huspd did not stop after --duration (log: {log.read_text()[-500:]})"
    # The loop kept its schedule: about 75 ATTITUDE frames; asserted generously.
    att = sum(isinstance(m, wire.Attitude) for m in _frames(out))
    assert att >= 0.5 * 1.5 * RATE_HZ, f"{att} ATTITUDE frames in 1.5 s at {RATE_HZ} Hz"


@pytest.mark.parametrize("kind", list(SOURCES))
def test_sigterm_stops_on_any_stream(kind, tmp_path):
    with _source(kind, tmp_path) as path:
        p, out, log = _start(tmp_path, "--no-calib", "--stream", path)
        try:
            assert _wait_for_frames(out, wire.Attitude, 5), "no ATTITUDE: the loop is stuck"
        finally:
            p.send_signal(signal.SIGTERM)
            t0 = time.monotonic()
            code = _wait(p, STOP_BOUND_S)
    assert code == 0, f"huspd ignored SIGTERM (log: {log.read_text()[-500:]})"
    assert time.monotonic() - t0 < STOP_BOUND_S
    msgs = _frames(out)
    assert isinstance(msgs[-1], wire.StatusReport)  # the clean stop's last STATUS


def test_garbage_stream_warnings_are_rate_limited(tmp_path):
    p, out, log = _start(tmp_path, "--no-calib", "--stream", "/dev/urandom", "--duration", "2")
    assert _wait(p, 2 + STOP_BOUND_S) == 0
    warnings = [line for line in log.read_text().splitlines() if "motion stream" in line]
    assert 1 <= len(warnings) <= 3, warnings  # the first bad line, not one per tick


def test_calibration_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "calibration.fifo"
    os.mkfifo(fifo)
    p, out, log = _start(tmp_path, "--calib", str(fifo), "--duration", "0.5")
    assert _wait(p, 0.5 + STOP_BOUND_S) == 0
    assert "not a regular file (a FIFO)" in log.read_text()
    st = [m for m in _frames(out) if isinstance(m, wire.StatusReport)]
    assert st and st[-1].status & wire.Status.CALIB_REJECTED
    assert not st[-1].status & wire.Status.CALIBRATED
    p, out, log = _start(tmp_path, "--calib", str(fifo), "--calib-strict", "--duration", "0.5")
    assert _wait(p, STOP_BOUND_S) == 2


# ---- SIGHUP with a bad calibration file ----------------------------------------------------

_CAL_KEYS = [
    ("probe_id", "husp-0042"),
    ("date", None),
    ("parts", "gyro acc mag"),
    ("gyro_bias_radps", "0 0 0.01"),
    ("gyro_var_radps2", "1e-06 1e-06 1e-06"),
    ("acc_var_mps2_2", "0.0004 0.0004 0.0004"),
    ("mag_var_ut2", "0.36 0.36 0.36"),
    ("acc_offset_mps2", "0 0 0"),
    ("acc_scale", "1 1 1"),
    ("mag_hard_iron_ut", "0 0 0"),
    ("mag_soft_iron", "1 0 0 0 1 0 0 0 1"),
    ("mag_field_ut", "45.3"),
    ("mag_residual_rel", "0.01"),
    ("mag_coverage", "0.9"),
    ("temp_c", "25"),
]


def _write_calibration(path: Path, date: str) -> None:
    """A calibration file in the firmware's format (docs/calibration.md), CRC-32 last."""
    body = "HUSP-CALIBRATION 1\n" + "".join(
        f"{k} = {date if v is None else v}\n" for k, v in _CAL_KEYS
    )
    tmp = path.with_suffix(".tmp")
    tmp.write_text(body + f"crc32 = 0x{zlib.crc32(body.encode()):08x}\n")
    tmp.replace(path)


def _hup_and_wait(p: subprocess.Popen, out: Path, n_cal: int) -> None:
    """SIGHUP, then wait for the reload's CALIBRATION frame and 10 ATTITUDE frames after it."""
    p.send_signal(signal.SIGHUP)
    end = time.monotonic() + 5.0
    while time.monotonic() < end:
        msgs = _frames(out)
        cal_at = [i for i, m in enumerate(msgs) if isinstance(m, wire.Calibration)]
        if len(cal_at) >= n_cal:
            if sum(isinstance(m, wire.Attitude) for m in msgs[cal_at[n_cal - 1] :]) >= 10:
                return
        time.sleep(0.05)


def test_sighup_with_a_corrupt_file_keeps_the_calibration(tmp_path):
    cal = tmp_path / "calibration.txt"
    _write_calibration(cal, "2026-12-12T10:00:00Z")
    p, out, log = _start(tmp_path, "--calib", str(cal))
    try:
        assert _wait_for_frames(out, wire.Attitude, 10)
        data = bytearray(cal.read_bytes())
        data[40] ^= 0x01  # one flipped bit: the CRC no longer matches
        cal.write_bytes(bytes(data))
        _hup_and_wait(p, out, 2)
        cal.unlink()  # gone: the same
        _hup_and_wait(p, out, 3)
        _write_calibration(cal, "2026-12-17T12:00:00Z")  # a good one again
        _hup_and_wait(p, out, 4)
    finally:
        p.send_signal(signal.SIGTERM)
        code = _wait(p, STOP_BOUND_S)
    assert code == 0
    msgs = _frames(out)
    cal_at = [i for i, m in enumerate(msgs) if isinstance(m, wire.Calibration)]
    assert len(cal_at) == 4, log.read_text()
    dates = [msgs[i].date for i in cal_at]
    assert dates == ["2026-12-12T10:00:00Z"] * 3 + ["2026-12-17T12:00:00Z"]
    assert all(msgs[i].parts == 7 and msgs[i].gyro_bias[2] == pytest.approx(0.01) for i in cal_at)
    rejected = [False, True, True, False]
    for k, i in enumerate(cal_at):
        end = cal_at[k + 1] if k + 1 < len(cal_at) else len(msgs)
        if k > 0:  # the reload's outcome goes out at once, right after the CALIBRATION
            st = msgs[i + 1]
            assert isinstance(st, wire.StatusReport)
            assert st.status & wire.Status.CALIBRATED
            assert bool(st.status & wire.Status.CALIB_REJECTED) == rejected[k]
        att = [m for m in msgs[i:end] if isinstance(m, wire.Attitude)]
        assert len(att) >= 10
        assert all(m.status & wire.Status.CALIBRATED for m in att)
        assert all(bool(m.status & wire.Status.CALIB_REJECTED) == rejected[k] for m in att)
    text = log.read_text()
    assert "checksum mismatch" in text and "keeping the calibration in use" in text
    assert "not found; keeping the calibration in use" in text
