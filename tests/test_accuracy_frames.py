"""Frame conversions between BROAD (IMU frame, ENU) and ours (probe FRD, NED), and every
filter's frame handling, on a synthetic static case with a known attitude."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from husp.accuracy import frames, peers
from husp.accuracy.metrics import error_angles
from husp.accuracy.resample import Stream
from husp.rotations import qrotate, quat_from_euler_zyx

G = 9.81
H_NED = np.array([25.0, 1.0, 38.0])  # µT, a mid-latitude field (dip ≈ 57°)
EULER = np.radians([20.0, -10.0, 40.0])  # roll, pitch, yaw


def _static_imu_sample():
    """Accelerometer and magnetometer in BROAD's IMU frame for the attitude EULER."""
    q_b_ned = quat_from_euler_zyx(EULER)[0]
    r_nb = Rotation.from_quat(np.r_[q_b_ned[1:], q_b_ned[0]]).as_matrix()
    acc_b = r_nb.T @ np.array([0.0, 0.0, -G])  # the paper: z = -g·x at rest
    mag_b = r_nb.T @ H_NED
    return q_b_ned, frames.R_B_I.T @ acc_b, frames.R_B_I.T @ mag_b


def test_euler_convention_matches_eq_1_to_4():
    q = quat_from_euler_zyx(EULER)[0]
    r_nb = Rotation.from_quat(np.r_[q[1:], q[0]]).as_matrix()
    phi, theta, psi = EULER
    rx = np.array([[1, 0, 0], [0, np.cos(phi), np.sin(phi)], [0, -np.sin(phi), np.cos(phi)]])
    ry = np.array(
        [[np.cos(theta), 0, -np.sin(theta)], [0, 1, 0], [np.sin(theta), 0, np.cos(theta)]]
    )
    rz = np.array([[np.cos(psi), np.sin(psi), 0], [-np.sin(psi), np.cos(psi), 0], [0, 0, 1]])
    np.testing.assert_allclose(r_nb.T, rx @ ry @ rz, atol=1e-12)  # E_n^b


def test_probe_estimate_to_broad_frame_on_static_case():
    q_b_ned, acc_i, mag_i = _static_imu_sample()
    q_i_enu = frames.probe_quat_to_broad(q_b_ned[None])[0]
    # the converted attitude takes the IMU's readings to ENU: gravity's reaction up, field N/up
    np.testing.assert_allclose(qrotate(q_i_enu, acc_i), [0.0, 0.0, G], atol=1e-9)
    np.testing.assert_allclose(qrotate(q_i_enu, mag_i), [H_NED[1], H_NED[0], -H_NED[2]], atol=1e-9)
    # BROAD's start (TRIAD from the first sample) gives the same attitude (up to the small
    # east component of H, which TRIAD folds into north: heading off by atan(1/25))
    e = error_angles(frames.quat_from_acc_mag_enu(acc_i, mag_i)[None], q_i_enu[None])
    assert np.degrees(e.inclination[0]) < 1e-6
    assert np.degrees(e.heading[0]) == pytest.approx(np.degrees(np.arctan2(1.0, 25.0)), abs=1e-6)
    # and back
    np.testing.assert_allclose(
        np.abs(frames.broad_quat_to_probe(q_i_enu[None])[0] @ q_b_ned), 1.0, atol=1e-12
    )
    # sensors into the probe frame: level IMU (z up, reads +g) is a level probe (reads -g on z)
    np.testing.assert_allclose(frames.imu_to_probe(np.array([[0.0, 0.0, G]])), [[0.0, 0.0, -G]])


def _static_stream(n=150, rate=30.0):
    q_b_ned, acc_i, mag_i = _static_imu_sample()
    ref = frames.probe_quat_to_broad(q_b_ned[None])[0]
    rng = np.random.default_rng(7)
    t = (np.arange(n) + 0.5) / rate
    return Stream(
        trial="99_undisturbed_static",
        rate_label="30",
        rate=rate,
        t=t,
        t_eval=t + 0.5 / rate,
        gyr=rng.normal(0.0, 0.002, (n, 3)),
        acc=acc_i + rng.normal(0.0, 0.02, (n, 3)),
        mag=mag_i + rng.normal(0.0, 0.2, (n, 3)),
        ref=np.tile(ref, (n, 1)),
        movement=np.ones(n, bool),
    )


PEERS = [n for n in peers.FILTERS if not n.startswith("husp")]


@pytest.mark.parametrize("name", PEERS)
def test_each_peer_holds_a_known_static_attitude(name):
    stream = _static_stream()
    run = peers.FILTERS[name].run(stream)
    e = error_angles(run.quat, stream.ref)
    # from BROAD's start every filter sits on the attitude; the heading differs from ours only
    # by the east component of H, which a compass treats as declination (atan(1/25) = 2.3°)
    assert np.degrees(e.inclination[-30:]).max() < 1.0, name
    assert np.degrees(e.total[-30:]).max() < 3.5, name


def test_fusion_enu_convention_is_avoided_for_a_reason():
    """imufusion 1.3.3's ENU convention reports a sensor aligned with ENU as yawed by 90°,
    its NWU convention does not: why peers.py runs Fusion in NWU and rotates the result."""
    imufusion = pytest.importorskip("imufusion")

    def settle(convention, acc, mag):
        ahrs = imufusion.Ahrs()
        ahrs.set_settings(
            imufusion.AhrsSettings(sample_rate=100.0, convention=convention, gain=0.5)
        )
        ahrs.set_sample_period(0.01)
        for _ in range(600):
            ahrs.update(np.zeros(3), np.array(acc), np.array(mag))
        return ahrs.get_quaternion()

    q_nwu = settle(imufusion.CONVENTION_NWU, [0, 0, 1.0], [20.0, 0, -40.0])  # x north
    np.testing.assert_allclose(np.abs(q_nwu[0]), 1.0, atol=1e-3)
    q_enu = settle(imufusion.CONVENTION_ENU, [0, 0, 1.0], [0, 20.0, -40.0])  # y north
    assert abs(abs(q_enu[0]) - 1.0) > 0.1  # not identity: the convention bug
