"""huspd as a subprocess against hostile inputs, on real endless sources: a motion stream
from /dev/urandom, /dev/zero, a FIFO fed garbage without end, a FIFO whose writer never
writes, a line that never ends, and a flood of valid lines. In every case --duration and
SIGTERM stop it promptly and the loop keeps producing frames on schedule. A FIFO as the
calibration file is refused without blocking."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from husp.paths import in_ci
from husp.probe import wire
from husp.probe.virtual import STREAM_HEADER, huspd_path

STOP_BOUND_S = 3.0  # generous: guards a hang or a spin, not a speed
RATE_HZ = 50


@pytest.fixture(scope="module", autouse=True)
def _need_huspd():
    if not huspd_path().exists():
        if in_ci():
            pytest.fail(f"{huspd_path()} missing under CI: `make firmware` must build it")
        pytest.skip(f"{huspd_path()} not built (make firmware)")


_VALID_LINE = "0.0,0,0,0,0,0,-9.80665,25.483,0,37.297,0,0,0"

# FIFO writers: shell commands whose output goes into the FIFO (real processes, so a
# flood outpaces huspd's reading and the FIFO is never empty).
SOURCES = {
    "urandom": "/dev/urandom",
    "zero": "/dev/zero",
    "fifo-garbage": "exec cat /dev/urandom",
    "fifo-silent": "exec sleep 60",  # a writer that holds the FIFO open and never writes
    "fifo-endless-line": "yes 1111111111111111 | tr -d '\\n'",  # never a newline
    "fifo-valid-flood": f"echo {STREAM_HEADER}; exec yes {_VALID_LINE}",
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
