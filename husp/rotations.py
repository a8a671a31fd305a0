"""Rotations in the project's conventions, one home for every caller (simulator, accuracy
benchmark, case engine, server).

Euler angles: Z-Y-X, [roll φ, pitch θ, yaw ψ], with E_n^b = R_x(φ)·R_y(θ)·R_z(ψ) mapping
n-frame vectors into b (the paper's eq. 1-4; docs/architecture.md). The active rotation
b -> n (or b -> pad) is its transpose, R_z(ψ)·R_y(θ)·R_x(φ).

Quaternions: (w, x, y, z), Hamilton product. A quaternion q of a frame A relative to a
frame B maps A-coordinates to B-coordinates: v_B = q ⊗ v_A ⊗ q*.

Only numpy at import time: the virtual probe's feeder process imports this module and must
start fast. The closed forms here run vectorised on whole recordings and per sample in the
live stream, where scipy's Rotation would be slower and would canonicalise signs
differently; it serves for the matrix -> quaternion conversion.
"""

from __future__ import annotations

import numpy as np

# --- angle wrapping ----------------------------------------------------------------------


def wrap_rad(a):
    """Angles (float or array) wrapped to [−π, π)."""
    if not isinstance(a, float | int):
        a = np.asarray(a)
    return (a + np.pi) % (2 * np.pi) - np.pi


def wrap_deg(a):
    """Angles in degrees (float or array) wrapped to [−180, 180)."""
    if not isinstance(a, float | int):
        a = np.asarray(a)
    return (a + 180.0) % 360.0 - 180.0


# --- Euler angles ------------------------------------------------------------------------


def dcm_nb(euler: np.ndarray) -> np.ndarray:
    """E_n^b = R_x(φ)·R_y(θ)·R_z(ψ) (eq. 1–4) for euler (..., 3) = [φ, θ, ψ] rad; (..., 3, 3)."""
    euler = np.asarray(euler, dtype=float)
    cf, sf = np.cos(euler[..., 0]), np.sin(euler[..., 0])
    ct, st = np.cos(euler[..., 1]), np.sin(euler[..., 1])
    cp, sp = np.cos(euler[..., 2]), np.sin(euler[..., 2])
    e = np.empty(euler.shape[:-1] + (3, 3))
    e[..., 0, 0] = ct * cp
    e[..., 0, 1] = ct * sp
    e[..., 0, 2] = -st
    e[..., 1, 0] = sf * st * cp - cf * sp
    e[..., 1, 1] = sf * st * sp + cf * cp
    e[..., 1, 2] = sf * ct
    e[..., 2, 0] = cf * st * cp + sf * sp
    e[..., 2, 1] = cf * st * sp - sf * cp
    e[..., 2, 2] = cf * ct
    return e


def euler_zyx_to_matrix(roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """The active rotation R_z(yaw)·R_y(pitch)·R_x(roll) (b -> n), angles in degrees: the
    transpose of dcm_nb."""
    return dcm_nb(np.radians([roll_deg, pitch_deg, yaw_deg])).T


def matrix_to_euler_zyx(rot: np.ndarray) -> tuple[float, float, float]:
    """Inverse of euler_zyx_to_matrix: (roll_deg, pitch_deg, yaw_deg)."""
    pitch = np.arcsin(np.clip(-rot[2, 0], -1.0, 1.0))
    roll = np.arctan2(rot[2, 1], rot[2, 2])
    yaw = np.arctan2(rot[1, 0], rot[0, 0])
    return float(np.degrees(roll)), float(np.degrees(pitch)), float(np.degrees(yaw))


def rotation_angle_deg(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Angle (degrees) of the rotation r1^T·r2; works on stacks (..., 3, 3)."""
    tr = np.einsum("...ji,...ji->...", r1, r2)  # trace(r1^T r2)
    return np.degrees(np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)))


def body_rates(euler: np.ndarray, euler_rate: np.ndarray) -> np.ndarray:
    """Body rates ω (b frame) from Euler angles and rates: eq. 6 solved for ω."""
    f, t = euler[..., 0], euler[..., 1]
    df, dt, dp = euler_rate[..., 0], euler_rate[..., 1], euler_rate[..., 2]
    wx = df - np.sin(t) * dp
    wy = np.cos(f) * dt + np.sin(f) * np.cos(t) * dp
    wz = -np.sin(f) * dt + np.cos(f) * np.cos(t) * dp
    return np.stack([wx, wy, wz], axis=-1)


def euler_rates(euler: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Eq. 6: Euler rates from body rates (singular at θ = ±90°)."""
    f, t = euler[..., 0], euler[..., 1]
    wx, wy, wz = omega[..., 0], omega[..., 1], omega[..., 2]
    df = wx + np.sin(f) * np.tan(t) * wy + np.cos(f) * np.tan(t) * wz
    dt = np.cos(f) * wy - np.sin(f) * wz
    dp = (np.sin(f) * wy + np.cos(f) * wz) / np.cos(t)
    return np.stack([df, dt, dp], axis=-1)


# --- quaternions -------------------------------------------------------------------------


def qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p ⊗ q of (..., 4) arrays."""
    pw, px, py, pz = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    qw, qx, qy, qz = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def qconj(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def qnormalize(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def qrotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """q ⊗ v ⊗ q*: v (..., 3) from q's source frame into its target frame."""
    v = np.asarray(v, dtype=float)
    vq = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    return qmul(qmul(q, vq), qconj(q))[..., 1:]


def qfrom_axis_angle(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def qfrom_matrix(r: np.ndarray) -> np.ndarray:
    """Quaternion of rotation matrix r (3, 3) (v_B = r v_A), w >= 0."""
    from scipy.spatial.transform import Rotation  # scipy takes a second to import

    x, y, z, w = Rotation.from_matrix(r).as_quat()
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q


def quat_from_euler_zyx(euler: np.ndarray) -> np.ndarray:
    """q(b -> n) from roll, pitch, yaw (N, 3) rad with E_n^b = R_x(φ)·R_y(θ)·R_z(ψ) (the paper's
    eq. 1-4: E maps n-vectors into b), i.e. q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)."""
    e = np.atleast_2d(np.asarray(euler, dtype=float))
    half = 0.5 * e
    cr, sr = np.cos(half[:, 0]), np.sin(half[:, 0])
    cp, sp = np.cos(half[:, 1]), np.sin(half[:, 1])
    cy, sy = np.cos(half[:, 2]), np.sin(half[:, 2])
    return np.stack(
        [
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ],
        axis=1,
    )


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation between rows of q0 and q1 at fractions u (N,), taking
    the shorter arc. NaN rows stay NaN."""
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    u = np.asarray(u, dtype=float)[:, None]
    dot = np.sum(q0 * q1, axis=1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    small = sin < 1e-9
    with np.errstate(invalid="ignore", divide="ignore"):
        a = np.where(small, 1.0 - u, np.sin((1.0 - u) * theta) / sin)
        b = np.where(small, u, np.sin(u * theta) / sin)
    return qnormalize(a * q0 + b * q1)
