"""The orientation core's rig criteria (issue 2, tests/test_sim_rig.py) for the IMPROVED
variant: the simulated servo-rig tests 1-3 at 30 Hz and the yaw-bias experiment, through the
same simulator and the real C filter."""

import dataclasses

import numpy as np
import pytest

from husp import fusion
from husp.sim.rig import BIAS_DPS, filter_params, run_rig_test

SEED = 1


@pytest.fixture(scope="module", params=[1, 2, 3], ids=["test1", "test2", "test3"])
def rig(request):
    return run_rig_test(request.param, seed=SEED, variant="improved")


def test_improved_holds_noise_lag_and_moves(rig):
    assert np.all(rig.max_hold_error_deg < 1.0), rig.max_hold_error_deg
    assert np.all(rig.noise_ratio >= 5.0), (rig.est_noise_deg, rig.raw_noise_deg)
    assert abs(rig.lag_s[rig.axis]) < 1.0 / rig.samples.rate_hz, rig.lag_s
    assert np.all(rig.rmse_deg < 1.0), rig.rmse_deg


def test_improved_estimates_a_1_dps_yaw_bias_within_005_dps_after_60_s():
    # the sim helper's bias experiment (husp.sim.rig.run_bias_experiment) with the improved
    # variant; its bias is the whole yaw-rate bias x . bias3 + b
    from husp.rotations import wrap_rad
    from husp.sim.motion import Static
    from husp.sim.mpu9150 import Mpu9150Config, Mpu9150Model

    t_eval = 60.0
    motion = Static(euler=(0.0, 0.0, np.radians(30.0)), duration=t_eval + 5.0)
    cfg = Mpu9150Config(gyro_bias=[0.0, 0.0, np.radians(BIAS_DPS)])
    s = Mpu9150Model(cfg).simulate(motion, 30.0, SEED)
    params = filter_params(s, (0.0, 10.0), variant="improved", learn_s=None)
    res = fusion.run_recording(
        s.gyr, s.acc, s.mag, s.dt, dataclasses.replace(params, variant="improved")
    )
    euler, bias = res.euler, res.bias
    k = int(np.searchsorted(s.t, t_eval))
    assert np.degrees(abs(bias[k] - s.gyro_bias[k, 2])) < 0.05
    err = wrap_rad(euler[:, 2] - s.truth.euler[:, 2])
    m = (s.t >= 1.0) & (s.t <= t_eval)
    assert np.degrees(np.max(np.abs(err[m]))) < 1.0
