"""BROAD's error metric (Laidig et al. 2021, §"Evaluation").

For each sample the error quaternion in the earth frame is q_err = q_est ⊗ q_ref⁻¹. Its
total angle is 2·acos(|w|); splitting it into a rotation about the earth's vertical and a
rotation about a horizontal axis gives the heading error 2·atan(|z / w|) and the inclination
error 2·acos(√(w² + z²)). Each is reported as an RMSE over the samples where `movement`
is true (and the optical reference exists), in degrees.
"""

from dataclasses import dataclass

import numpy as np

from husp.rotations import qconj, qmul


@dataclass(frozen=True)
class ErrorAngles:
    """Per-sample error angles in radians (NaN where the reference is missing)."""

    heading: np.ndarray
    inclination: np.ndarray
    total: np.ndarray


@dataclass(frozen=True)
class Rmse:
    heading_deg: float
    inclination_deg: float
    total_deg: float
    samples: int  # samples the RMSE is taken over


def error_angles(q_est: np.ndarray, q_ref: np.ndarray) -> ErrorAngles:
    """BROAD's per-sample heading, inclination and total error between (N, 4) arrays."""
    e = qmul(q_est, qconj(q_ref))
    w = np.abs(e[:, 0])
    z = np.abs(e[:, 3])
    with np.errstate(invalid="ignore", divide="ignore"):
        total = 2.0 * np.arccos(np.clip(w, 0.0, 1.0))
        heading = 2.0 * np.arctan2(z, w)  # = 2·atan(|z/w|), safe at w = 0
        inclination = 2.0 * np.arccos(np.clip(np.sqrt(w * w + z * z), 0.0, 1.0))
    return ErrorAngles(heading=heading, inclination=inclination, total=total)


def rmse(errors: ErrorAngles, movement: np.ndarray) -> Rmse:
    """RMSE in degrees over the samples with movement true and a valid reference."""
    mask = np.asarray(movement, dtype=bool) & np.isfinite(errors.total)
    if not mask.any():
        raise ValueError("no sample with movement and a valid reference")

    def one(x: np.ndarray) -> float:
        return float(np.degrees(np.sqrt(np.mean(x[mask] ** 2))))

    return Rmse(one(errors.heading), one(errors.inclination), one(errors.total), int(mask.sum()))
