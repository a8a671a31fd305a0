"""BROAD's error metric on synthetic quaternions with known error angles."""

import numpy as np
import pytest

from husp.accuracy.metrics import error_angles, rmse
from husp.rotations import qfrom_axis_angle, qmul, qnormalize


def _random_quats(n, seed=1):
    return qnormalize(np.random.default_rng(seed).normal(size=(n, 4)))


def test_pure_heading_error_in_earth_frame():
    q_ref = _random_quats(50)
    err = qfrom_axis_angle([0, 0, 1], np.radians(7.0))  # about the earth's vertical
    q_est = qmul(err, q_ref)  # q_err = q_est ⊗ q_ref⁻¹ is applied on the earth side
    e = error_angles(q_est, q_ref)
    np.testing.assert_allclose(np.degrees(e.heading), 7.0, atol=1e-9)
    np.testing.assert_allclose(np.degrees(e.inclination), 0.0, atol=1e-4)
    np.testing.assert_allclose(np.degrees(e.total), 7.0, atol=1e-9)


def test_pure_inclination_error_and_sign_invariance():
    q_ref = _random_quats(50, seed=2)
    err = qfrom_axis_angle([1, 2, 0], np.radians(4.0))  # about a horizontal axis
    q_est = -qmul(err, q_ref)  # q and -q are the same attitude
    e = error_angles(q_est, q_ref)
    np.testing.assert_allclose(np.degrees(e.inclination), 4.0, atol=1e-9)
    np.testing.assert_allclose(np.degrees(e.heading), 0.0, atol=1e-4)
    np.testing.assert_allclose(np.degrees(e.total), 4.0, atol=1e-9)


def test_body_side_error_is_not_mistaken_for_heading():
    # a rotation about the BODY's z axis is a heading error only when the body is level
    q_ref = qfrom_axis_angle([1, 0, 0], np.radians(90.0))[None]  # body z now horizontal
    q_est = qmul(q_ref, qfrom_axis_angle([0, 0, 1], np.radians(10.0)))
    e = error_angles(q_est, q_ref)
    assert np.degrees(e.inclination[0]) == pytest.approx(10.0, abs=1e-9)
    assert np.degrees(e.heading[0]) == pytest.approx(0.0, abs=1e-4)


def test_combined_error_and_rmse_over_movement_only():
    q_ref = _random_quats(4, seed=3)
    head = qfrom_axis_angle([0, 0, 1], np.radians(3.0))
    incl = qfrom_axis_angle([0, 1, 0], np.radians(4.0))
    q_est = qmul(qmul(head, incl), q_ref)
    e = error_angles(q_est, q_ref)
    # heading and inclination parts recombine to the total: cos(t/2) = cos(h/2)·cos(i/2)
    np.testing.assert_allclose(
        np.cos(e.total / 2), np.cos(e.heading / 2) * np.cos(e.inclination / 2), atol=1e-12
    )
    np.testing.assert_allclose(np.degrees(e.heading), 3.0, atol=1e-9)
    np.testing.assert_allclose(np.degrees(e.inclination), 4.0, atol=1e-9)
    # RMSE: samples outside the movement phase and NaN references do not count
    q_est2 = q_est.copy()
    q_est2[0] = qmul(qfrom_axis_angle([0, 0, 1], np.radians(90.0)), q_ref[0])
    ref2 = q_ref.copy()
    ref2[3] = np.nan
    r = rmse(error_angles(q_est2, ref2), np.array([False, True, True, True]))
    assert r.samples == 2
    assert r.heading_deg == pytest.approx(3.0, abs=1e-9)
    assert r.total_deg == pytest.approx(np.degrees(e.total[1]), abs=1e-9)
    with pytest.raises(ValueError):
        rmse(e, np.zeros(4, bool))
