"""The ctypes binding over the C dual EKF (husp/fusion.py): layout, defaults from C, batch
against per-sample updates, convergence, flags, the quaternion convention, errors."""

import ctypes
import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from husp import fusion
from husp.fusion import DualEKF, Flag, FusionParams, run_recording

G = 9.80665
FIELD = np.array([25.483, -0.0089, 37.297])


def e_nb(euler):
    """E_n^b = R_x(roll) R_y(pitch) R_z(yaw) (eq. 1-4), via scipy: (b->n rotation)^T."""
    roll, pitch, yaw = euler
    return Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix().T


GYRO_SD = np.radians(0.028)


def static_recording(euler, n, seed=1, gyro_sd=GYRO_SD, acc_sd=0.022, mag_sd=0.6):
    rng = np.random.default_rng(seed)
    E = e_nb(euler)
    acc = -G * E[:, 2] + acc_sd * rng.standard_normal((n, 3))
    mag = E @ FIELD + mag_sd * rng.standard_normal((n, 3))
    gyr = gyro_sd * rng.standard_normal((n, 3))
    return gyr, acc, mag


def test_struct_layout_matches_c():
    lib = fusion.load_library()
    c_params = FusionParams().to_c()  # the binding's ctypes mirror of HuspFusionParams
    assert lib.husp_fusion_sizeof_params() == ctypes.sizeof(c_params)
    # (the state struct's size is checked by load_library itself, which refuses a mismatch)
    # The dataclass mirrors the C struct field for field.
    assert [f.name for f in dataclasses.fields(FusionParams)] == [
        n for n, _ in type(c_params)._fields_
    ]
    # ...and a round trip through C keeps every value.
    p = FusionParams(
        gyro_var=(1e-6, 2e-6, 3e-6), learn_ref_samples=7, gimbal_cos=0.1,
        improved={"features": 5, "rest_time": 2.5},
    )  # fmt: skip
    q = FusionParams.from_c(p.to_c())
    assert q.variant == p.variant
    assert q.improved.keys() == p.improved.keys()
    for name, v in p.improved.items():
        assert np.isclose(q.improved[name], v, rtol=1e-6), name
    for f in dataclasses.fields(FusionParams)[1:-1]:
        assert np.allclose(getattr(q, f.name), getattr(p, f.name), rtol=1e-6), f.name


def test_improved_params_state_and_flags_through_the_one_binding():
    """The improved variant's parameters go in through FusionParams (the public init), its
    three-axis gyro bias and rest flag come out in the state, its flags have names."""
    assert fusion.c_defaults("improved")["improved"]["features"] == sum(
        fusion.IMPROVED_FEATURES[n]
        for n in ("bias3", "exact", "midstamp", "gyro_err", "acc_lpf", "mag_gate", "mag_heading")
    )
    with pytest.raises(ValueError, match="unknown improved-variant parameter"):
        FusionParams(variant="improved", improved={"no_such": 1.0})
    with pytest.raises(ValueError, match=r"improved\.rest_tau is not valid: -1"):
        FusionParams(variant="improved", improved={"rest_tau": -1.0}).to_c()
    bias = np.array([0.01, -0.02, 0.005])
    euler = (0.2, -0.1, 1.0)
    n = 30 * 20
    gyr, acc, mag = static_recording(euler, n, gyro_sd=0.0, acc_sd=0.0, mag_sd=0.0)
    gyr = gyr + bias
    ekf = DualEKF(FusionParams(variant="improved", improved={"rest_time": 1.0}))
    flags = Flag.NONE
    for k in range(n):
        flags = ekf.update(gyr[k], acc[k], mag[k], 1 / 30)
    s = ekf.state()
    assert Flag.IMP_REST in flags and s.rest and s.counters["n_rest"] > 0
    np.testing.assert_allclose(s.gyro_bias, bias, atol=3e-4)
    # With BIAS3 off the variant learns no all-axis bias: only the yaw-rate one, along x.
    ekf = DualEKF(FusionParams(variant="improved", improved={"features": 0}))
    for k in range(60):
        ekf.update(gyr[k], acc[k], mag[k], 1 / 30)
    s = ekf.state()
    np.testing.assert_allclose(s.gyro_bias, s.tilt_x * s.bias, atol=1e-7)


def test_flags_match_c():
    lib = fusion.load_library()
    for f in Flag:
        if f.value:
            bit = f.value.bit_length() - 1
            assert lib.husp_fusion_flag_name(bit).decode() == f.name


def test_defaults_come_from_c():
    c = FusionParams().to_c()  # a mirror of HuspFusionParams, overwritten by C's defaults
    fusion.load_library().husp_fusion_default_params(ctypes.byref(c))
    p = FusionParams()
    assert p.variant == "paper"
    assert p.gravity == pytest.approx(c.gravity)
    assert p.gyro_var == tuple(c.gyro_var)
    assert p.ref_field == pytest.approx(tuple(c.ref_field))
    assert FusionParams(variant="improved").variant == "improved"
    assert FusionParams(variant="improved").to_c().variant == 1
    with pytest.raises(ValueError):
        FusionParams(variant="nope")
    # explicit values are kept (and vectors normalised to tuples of floats)
    p = FusionParams(gravity=9.8, mag_var=np.array([1, 2, 3]))
    assert p.gravity == 9.8 and p.mag_var == (1.0, 2.0, 3.0)
    # C's husp_fusion_params_check names the bad field
    with pytest.raises(ValueError, match="acc_var"):
        DualEKF(FusionParams(acc_var=(0.0, 1.0, 1.0)))
    with pytest.raises(ValueError, match="gimbal_cos"):
        run_recording(np.zeros((3, 3)), np.zeros((3, 3)), None, 0.03, FusionParams(gimbal_cos=2))


def test_batch_equals_per_sample():
    rng = np.random.default_rng(5)
    n = 300
    gyr, acc, mag = static_recording([0.2, -0.3, 1.0], n, seed=2)
    gyr += 0.3 * np.sin(np.arange(n) / 20.0)[:, None]  # some motion in the gyro
    dt = (1 / 30) * (1 + 0.05 * rng.standard_normal(n))
    valid = rng.random(n) > 0.3
    acc[40] = np.nan
    res = run_recording(gyr, acc, mag, dt, mag_valid=valid)
    ekf = DualEKF()
    for k in range(n):
        fl = ekf.update(gyr[k], acc[k], mag[k] if valid[k] else None, dt[k])
        assert fl == res.flags[k], k
        np.testing.assert_array_equal(ekf.euler, res.euler[k])
        np.testing.assert_array_equal(ekf.quat, res.quat[k])
        assert ekf.bias == res.bias[k]
    assert res.flags[40] & Flag.ACC_REJECTED
    # a scalar dt is the same as a constant array
    a = run_recording(gyr, acc, mag, 1 / 30)
    b = run_recording(gyr, acc, mag, np.full(n, 1 / 30))
    np.testing.assert_array_equal(a.euler, b.euler)


def test_static_pose_converges():
    truth = np.radians([15.0, -25.0, 130.0])
    gyr, acc, mag = static_recording(truth, 300, seed=3)
    res = run_recording(gyr, acc, mag, 1 / 30)
    assert res.flags[-1] == 0
    err = (res.euler[-1] - truth + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(np.degrees(err)) < 0.3)
    # The estimate over the last 5 s is much quieter than the raw per-sample angles.
    assert np.degrees(res.euler[-150:, 0].std()) < 0.05


def test_converges_from_wrong_initial_attitude():
    truth = np.radians([-10.0, 20.0, -60.0])
    gyr, acc, mag = static_recording(truth, 600, seed=4)
    params = FusionParams(init_tilt_var=0.25, init_yaw_var=1.0)
    res = run_recording(gyr, acc, mag, 1 / 30, params, init_euler=truth + np.radians(25))
    err = (res.euler[-1] - truth + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(np.degrees(err)) < 0.5)


def test_quaternion_is_b_to_n():
    truth = np.radians([30.0, -40.0, 100.0])
    gyr, acc, mag = static_recording(truth, 60, seed=6, acc_sd=0, mag_sd=0, gyro_sd=0)
    ekf = DualEKF()
    ekf.start(acc[0], mag[0])
    w, x, y, z = ekf.quat
    ref = Rotation.from_euler("ZYX", truth[::-1]).as_quat()  # scipy: (x, y, z, w), b->n
    assert abs(np.dot([x, y, z, w], ref)) == pytest.approx(1.0, abs=1e-5)
    v_b = np.array([1.0, 0.0, 0.0])  # the probe's nose, in NED
    assert Rotation.from_quat([x, y, z, w]).apply(v_b) == pytest.approx(
        e_nb(truth).T @ v_b, abs=1e-4
    )


def test_bad_input_flagged_and_state_finite():
    gyr, acc, mag = static_recording([0.1, 0.2, 0.3], 10, seed=7)
    ekf = DualEKF()
    assert ekf.update(gyr[0], [np.nan, 0, -G], mag[0], 1 / 30) & Flag.NOT_STARTED
    assert ekf.start(acc[0], mag[0]) == Flag.NONE
    assert ekf.update([np.nan, 0, 0], acc[1], mag[1], 1 / 30) == Flag.GYRO_INVALID
    assert ekf.update(gyr[2], [0, 0, -25.0], mag[2], 1 / 30) == Flag.ACC_REJECTED
    assert ekf.update(gyr[3], acc[3], [np.inf, 0, 0], 1 / 30) == Flag.MAG_REJECTED
    assert ekf.update(gyr[4], acc[4], None, 1 / 30) == Flag.MAG_MISSING
    assert ekf.update(gyr[5], acc[5], mag[5], -1.0) == Flag.DT_INVALID
    s = ekf.state()
    assert s.started and s.counters["n_gyro_invalid"] == 1 and s.counters["n_dt_invalid"] == 1
    assert np.all(np.isfinite(s.euler)) and np.all(np.isfinite(s.tilt_P))
    with pytest.raises(ValueError):
        ekf.update([0, 0], acc[0], mag[0], 0.03)
    with pytest.raises(ValueError):
        run_recording(gyr, acc[:5], mag, 1 / 30)


def test_gimbal_sweep_stays_finite():
    """A full turn about the probe's y axis (through +-90 deg pitch): flagged, finite, and
    the attitude (as a quaternion) right all the way round."""
    n, dt, rate = 30 * 14, 1 / 30, 0.6
    t = np.arange(n) * dt
    on = (t > 1) & (t <= 1 + 2 * np.pi / rate)
    angle = np.cumsum(np.where(on, rate, 0.0)) * dt
    b_to_n = Rotation.from_euler("y", angle[:, None])  # turning about the probe's y axis
    E = b_to_n.inv().as_matrix()  # E_n^b
    rng = np.random.default_rng(9)
    acc = -G * E[:, :, 2] + 0.022 * rng.standard_normal((n, 3))
    mag = E @ FIELD + 0.6 * rng.standard_normal((n, 3))
    gyr = np.zeros((n, 3))
    gyr[:, 1] = np.where(on, rate, 0.0)
    res = run_recording(gyr, acc, mag, dt)
    assert np.all(np.isfinite(res.euler)) and np.all(np.isfinite(res.quat))
    assert np.count_nonzero(res.flags & Flag.GIMBAL) > 10
    assert not np.any(res.flags & (Flag.STATE_RESET | Flag.NUMERIC))
    est = Rotation.from_quat(res.quat[:, [1, 2, 3, 0]])
    err = np.degrees((est.inv() * b_to_n).magnitude())
    assert err[t > 1].max() < 1.5
    assert np.degrees(np.abs(res.euler[-1])).max() < 0.5


def test_rest_noise_sets_variances():
    rng = np.random.default_rng(8)
    gyr = 0.01 * rng.standard_normal((4000, 3))
    p = FusionParams().with_rest_noise(gyr=gyr)
    assert p.gyro_var == pytest.approx((1e-4,) * 3, rel=0.1)
    assert p.acc_var == FusionParams().acc_var


def test_missing_library_is_a_clear_error(tmp_path):
    code = (
        "import husp.fusion as f\n"
        "try:\n    f.DualEKF()\nexcept f.FusionLibraryError as e:\n    print(e)\n"
    )
    env = dict(os.environ, HUSP_FUSION_LIB=str(tmp_path / "nope.so"))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert "make firmware" in out.stdout, out.stderr
