"""The fixed rotations between BROAD's frames and ours.

BROAD: IMU frame I (its accelerometer reads +g along the upward axis at rest), earth ENU.
HUSP (docs/ conventions): probe frame b = FRD (x forward, y right, z down; the accelerometer
reads [0, 0, -g] at rest, level), earth n = NED.

We mount the probe frame on BROAD's IMU as I rotated 180° about its x axis (as the MPU-9150
driver maps its chip frame): x_b = x_I, y_b = -y_I, z_b = -z_I. Then a level IMU (z up)
is a level probe (z down), and the same physical attitude is
    q(I -> ENU) = Q_ENU_NED ⊗ q(b -> NED) ⊗ Q_B_I
with Q_ENU_NED the rotation taking NED coordinates to ENU (E = y_N, N = x_N, U = -z_N; 180°
about (1, 1, 0)/√2) and Q_B_I taking I coordinates to b coordinates (180° about x).
"""

import numpy as np

from husp.rotations import qconj, qfrom_matrix, qmul

_S = np.sqrt(0.5)
#: NED coordinates -> ENU coordinates.
Q_ENU_NED = np.array([0.0, _S, _S, 0.0])
#: BROAD IMU coordinates -> probe FRD coordinates (and back: a 180° rotation is its own inverse
#: up to sign).
Q_B_I = np.array([0.0, 1.0, 0.0, 0.0])
#: The same as matrices (v_to = M v_from).
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
R_B_I = np.diag([1.0, -1.0, -1.0])


def imu_to_probe(v_imu: np.ndarray) -> np.ndarray:
    """Sensor vectors (N, 3) from BROAD's IMU frame into the probe frame (gyr, acc, mag alike)."""
    return np.asarray(v_imu, dtype=float) @ R_B_I.T


def probe_quat_to_broad(q_b_ned: np.ndarray) -> np.ndarray:
    """Our estimate q(b -> NED) (N, 4) as BROAD's q(IMU -> ENU)."""
    return qmul(qmul(Q_ENU_NED, q_b_ned), qconj(Q_B_I))


def broad_quat_to_probe(q_i_enu: np.ndarray) -> np.ndarray:
    """BROAD's q(IMU -> ENU) (N, 4) as q(b -> NED)."""
    return qmul(qmul(qconj(Q_ENU_NED), q_i_enu), Q_B_I)


def quat_from_acc_mag_enu(acc: np.ndarray, mag: np.ndarray) -> np.ndarray:
    """Orientation IMU -> ENU from one accelerometer and one magnetometer sample (TRIAD):
    up along the specific force, east along mag × up, north = up × east. This is BROAD's
    start protocol: every filter begins from the first sample's acc and mag."""
    up = np.asarray(acc, dtype=float) / np.linalg.norm(acc)
    east = np.cross(mag, up)
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    # rows: the ENU axes in IMU coordinates, i.e. the matrix IMU -> ENU
    return qfrom_matrix(np.stack([east, north, up]))


#: Other earth frames peers use, as q(frame -> ENU).
Q_ENU_FROM = {
    "ENU": np.array([1.0, 0.0, 0.0, 0.0]),
    "NED": Q_ENU_NED,
    # NWU -> ENU: E = -W, N = N, U = U: +90° about z
    "NWU": np.array([_S, 0.0, 0.0, _S]),
}


def to_enu(q_i_frame: np.ndarray, frame: str) -> np.ndarray:
    """q(IMU -> frame) (N, 4) as q(IMU -> ENU)."""
    return qmul(Q_ENU_FROM[frame], q_i_frame)


def from_enu(q_i_enu: np.ndarray, frame: str) -> np.ndarray:
    """q(IMU -> ENU) as q(IMU -> frame)."""
    return qmul(qconj(Q_ENU_FROM[frame]), q_i_enu)
