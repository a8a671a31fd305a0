"""Attitude straight from one accelerometer + magnetometer sample (no gyro, no filter): the
tilt-compensated compass the rig report compares the dual EKF's noise against."""

import numpy as np

from husp.rotations import wrap_rad
from husp.sim.earth import SALAMANCA


def accel_mag_angles(acc: np.ndarray, mag: np.ndarray, field_ned=None) -> np.ndarray:
    """Euler angles (N, 3) rad from specific force and field in b. At rest f = −g·x with
    x = [−sin θ, sin φ cos θ, cos φ cos θ] (eq. 7, 12), so φ = atan2(−f_y, −f_z) and
    θ = atan2(f_x, √(f_y² + f_z²)); the field levelled by R_y(θ)ᵀR_x(φ)ᵀ is R_z(ψ)·H_n, whose
    horizontal angle is atan2(H_E, H_N) − ψ."""
    acc, mag = np.atleast_2d(acc), np.atleast_2d(mag)
    h = SALAMANCA.field_ned if field_ned is None else np.asarray(field_ned)
    roll = np.arctan2(-acc[:, 1], -acc[:, 2])
    pitch = np.arctan2(acc[:, 0], np.hypot(acc[:, 1], acc[:, 2]))
    cf, sf, ct, st = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    uy = cf * mag[:, 1] - sf * mag[:, 2]
    uz = sf * mag[:, 1] + cf * mag[:, 2]
    lx = ct * mag[:, 0] + st * uz
    yaw = wrap_rad(np.arctan2(h[1], h[0]) - np.arctan2(uy, lx))
    return np.stack([roll, pitch, yaw], axis=1)
