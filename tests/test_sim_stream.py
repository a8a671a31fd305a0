import subprocess
import sys

import numpy as np
import pytest

from husp.sim.earth import SALAMANCA
from husp.sim.stream import HEADER, export_stream, live_lines, stream_arrays


def _read(path):
    lines = path.read_text().splitlines()
    assert lines[0] == HEADER
    return np.loadtxt(path, delimiter=",", skiprows=1)


def test_ideal_export_of_the_static_profile(tmp_path):
    out = tmp_path / "s.csv"
    n = export_stream("static", 200.0, out, ideal=True, duration=2.0)
    d = _read(out)
    assert d.shape == (n, 13) and n == 401
    np.testing.assert_allclose(np.diff(d[:, 0]), 1 / 200.0, atol=1e-6)
    np.testing.assert_allclose(d[:, 4:7], [[0, 0, -SALAMANCA.gravity]] * n, atol=1e-5)
    np.testing.assert_allclose(d[:, 7:10], [SALAMANCA.field_ned] * n, atol=1e-5)
    np.testing.assert_allclose(d[:, 10:], 0, atol=1e-9)


def test_corrupted_export_has_noise_but_no_quantisation(tmp_path):
    t, gyr, acc, mag, eul = stream_arrays("test1", 250.0, ideal=False, seed=1, duration=5.0)
    assert len(t) == 1250
    assert 0.02 < np.degrees(gyr[:, 0].std()) < 0.1  # 0.005·√(π/2·42 Hz) ≈ 0.04 °/s
    lsb = np.radians(250) / 32768
    assert np.mean(np.abs(gyr / lsb - np.rint(gyr / lsb)) > 1e-3) > 0.5
    np.testing.assert_allclose(np.degrees(eul[0]), [0, 0, 75])


def test_rate_below_200_hz_is_refused():
    with pytest.raises(ValueError, match="200"):
        stream_arrays("static", 30.0)
    with pytest.raises(ValueError, match="unknown profile"):
        stream_arrays("nope", 200.0)


def test_cli_export(tmp_path):
    out = tmp_path / "t3.csv"
    r = subprocess.run(
        [sys.executable, "-m", "husp.cli", "sim", "export", "--profile", "test3", "--rate",
         "200", "--out", str(out), "--ideal", "--duration", "1"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert _read(out).shape == (201, 13)
    bad = subprocess.run(
        [sys.executable, "-m", "husp.cli", "sim", "export", "--profile", "x", "--rate", "200",
         "--out", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode != 0 and "unknown profile" in bad.stderr


def test_live_lines_for_a_turning_pose():
    clock = iter(np.arange(0, 100, 0.001))
    rate = np.radians(30.0)
    lines = list(
        live_lines(lambda t: ([0.0, 0.0, rate * t], [0.0, 0.0, 0.0]), 200.0,
                   clock=lambda: next(clock), sleep=lambda s: None, max_samples=50)
    )  # fmt: skip
    d = np.array([[float(v) for v in ln.split(",")] for ln in lines])
    assert d.shape == (50, 13)
    np.testing.assert_allclose(d[1:, 3], rate, rtol=1e-4)
    np.testing.assert_allclose(d[:, 6], -SALAMANCA.gravity, atol=1e-5)
    np.testing.assert_allclose(d[:, 12], np.degrees(rate * d[:, 0]), atol=1e-4)


def test_a_subnormal_value_is_written_as_zero():
    # Issue 14.1: a decaying value's residue (4.8e-322) was printed in full; huspd's reader
    # (glibc strtod: ERANGE) refused the line. The reader keeps sensor values as float32:
    # anything below its smallest normal number is written as 0.
    from husp.sim.stream import format_line

    line = format_line(1.5, (4.9e-324, -4.8e-322, 1e-39), (0, 2.2e-308, -9.8), (20, 0, 1e-5),
                       (1e-320, 0.0, 0.1))  # fmt: skip
    assert line == "1.500000,0,0,0,0,0,-9.8,20,0,1e-05,0.00000,0.00000,5.72958"


def test_live_lines_stamp_a_late_tick_with_its_time_and_do_not_burst():
    # A live reader (huspd) holds the latest line: a late tick carries its real time and
    # the motion since the previous one; the missed ticks are not sent afterwards.
    now = [0.0]

    def sleep(dt):
        now[0] += dt + (0.1 if 0.5 < now[0] < 0.51 else 0.0)  # one 100 ms hold-up

    rate = np.radians(30.0)
    lines = list(
        live_lines(lambda t: ([0.0, 0.0, rate * t], [0.0, 0.0, 0.0]), 200.0,
                   clock=lambda: now[0], sleep=sleep, max_samples=200)
    )  # fmt: skip
    d = np.array([[float(v) for v in ln.split(",")] for ln in lines])
    gaps = np.diff(d[:, 0])
    assert gaps.max() > 0.1 and gaps.min() > 0.004  # the late tick, and no burst after it
    np.testing.assert_allclose(d[1:, 3], rate, rtol=1e-4)  # the rate over the real interval
    np.testing.assert_allclose(d[:, 12], np.degrees(rate * d[:, 0]), atol=1e-4)
