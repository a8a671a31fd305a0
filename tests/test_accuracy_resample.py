"""Low-rate streams: intervals, averages, stamps at the interval middle, the reference there."""

import numpy as np
import pytest

from husp.accuracy.broad import Trial
from husp.accuracy.resample import interval_index, make_stream, reference_at
from husp.rotations import qfrom_axis_angle

NATIVE = 2000.0 / 7.0  # BROAD's 285.714 Hz: 9.52 native samples per 30 Hz interval


def _trial(n=3000, rate=NATIVE, spin=0.5):
    """A synthetic trial: gyro and accel ramps, mag = sample index, the reference a constant-rate
    rotation about z (spin rad/s)."""
    i = np.arange(n, dtype=float)
    t = i / rate
    ramp = np.stack([t, 2 * t, -t], axis=1)
    quat = np.stack([np.cos(spin * t / 2), 0 * t, 0 * t, np.sin(spin * t / 2)], axis=1)
    return Trial(
        name="99_undisturbed_synthetic",
        rate=rate,
        gyr=ramp.copy(),
        acc=ramp + 9.81,
        mag=np.stack([i, i, i], axis=1),
        quat=quat,
        movement=(i > n / 2),
    )


def test_interval_index_covers_each_interval_in_order():
    idx, k = interval_index(3000, NATIVE, 30.0)
    assert k == int(3000 * 30 / NATIVE)
    counts = np.bincount(idx[idx < k])
    assert set(counts) <= {9, 10} and counts.sum() == np.sum(idx < k)
    assert np.all(np.diff(idx) >= 0)
    # native sample i at i/NATIVE s belongs to the interval [k/30, (k+1)/30) containing it
    t = np.arange(3000) / NATIVE
    np.testing.assert_array_equal(idx[idx < k], np.floor(t * 30 + 1e-9).astype(int)[idx < k])
    with pytest.raises(ValueError):
        interval_index(100, 30.0, 30.0)


@pytest.mark.parametrize("rate", ["30", "100"])
def test_averages_sampled_mag_and_middle_stamps(rate):
    trial = _trial()
    s = make_stream(trial, rate)
    period = 1.0 / float(rate)
    np.testing.assert_allclose(s.t, (np.arange(len(s)) + 0.5) * period)
    np.testing.assert_allclose(s.t_eval, s.t + period / 2)
    idx, k = interval_index(len(trial), NATIVE, float(rate))
    for j in (0, 7, k - 1):
        members = np.flatnonzero(idx == j)
        np.testing.assert_allclose(s.gyr[j], trial.gyr[members].mean(axis=0))
        np.testing.assert_allclose(s.acc[j], trial.acc[members].mean(axis=0))
        # the ramp's average is the ramp at the members' mean time, close to the middle
        assert abs(s.gyr[j, 0] - s.t[j]) < 0.6 / NATIVE
        # magnetometer: one native sample, the one nearest the middle
        assert s.mag[j, 0] == np.round(s.t[j] * NATIVE)


def test_reference_slerped_at_the_evaluation_time():
    spin = 0.5
    trial = _trial(spin=spin)
    for eval_at in ("end", "middle"):
        s = make_stream(trial, "30", eval_at=eval_at)
        want = np.stack(
            [np.cos(spin * s.t_eval / 2), 0 * s.t_eval, 0 * s.t_eval, np.sin(spin * s.t_eval / 2)],
            1,
        )
        ok = np.isfinite(s.ref[:, 0])
        assert ok[:-1].all()
        np.testing.assert_allclose(s.ref[ok], want[ok], atol=1e-9)
        # movement by the nearest native sample at the evaluation time
        np.testing.assert_array_equal(
            s.movement,
            trial.movement[np.minimum(np.round(s.t_eval * NATIVE).astype(int), len(trial) - 1)],
        )


def test_reference_gap_stays_nan_and_native_is_passthrough():
    trial = _trial()
    trial.quat[100] = np.nan
    q = reference_at(trial, np.array([99.5, 100.5, 101.5, 99.0]) / NATIVE)
    assert np.isnan(q[0, 0]) and np.isnan(q[1, 0]) and np.isfinite(q[2, 0]) and np.isfinite(q[3, 0])
    native = make_stream(trial, "native")
    assert native.rate == NATIVE and len(native) == len(trial)
    assert native.ref is trial.quat
    assert qfrom_axis_angle([0, 0, 1], 0.0)[0] == 1.0


def test_loader_rejects_bad_files_clearly(tmp_path):
    import h5py

    from husp.accuracy.broad import BroadFormatError, load_trial, trial_paths

    (tmp_path / "garbage.hdf5").write_bytes(b"not hdf5")
    with pytest.raises(BroadFormatError, match="not a readable HDF5"):
        load_trial(tmp_path / "garbage.hdf5")
    with h5py.File(tmp_path / "partial.hdf5", "w") as f:
        f["imu_gyr"] = np.zeros((10, 3))
        f.attrs["sampling_rate"] = 100.0
    with pytest.raises(BroadFormatError, match="missing dataset"):
        load_trial(tmp_path / "partial.hdf5")
    with h5py.File(tmp_path / "nan.hdf5", "w") as f:
        for k in ("imu_acc", "imu_gyr", "imu_mag"):
            f[k] = np.full((10, 3), np.nan)
        f["opt_quat"] = np.zeros((10, 4))
        f["movement"] = np.ones(10, bool)
        f.attrs["sampling_rate"] = 100.0
    with pytest.raises(BroadFormatError, match="NaN"):
        load_trial(tmp_path / "nan.hdf5")
    assert [p.name for p in trial_paths(tmp_path)] == ["garbage.hdf5", "nan.hdf5", "partial.hdf5"]
