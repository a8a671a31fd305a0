"""The pose model: probe pose on the pad, the probe frame, and the image plane.

Frames (all lengths mm; see docs/case-format.md, "The pose model"):

- pad frame P: origin at the pad's reference point; x forward (away from the trainee),
  y right, z down into the skin. The pad surface is z = 0.
- probe frame b: origin at the contact point (centre of the transducer face); x forward
  (the elevational axis, normal to the image plane), y right (along the array, the image's
  column direction), z down (the beam axis, the image's depth direction). This is the
  project's probe/body frame (x forward, y right, z down).
- recording frame R: the frame of the case's tracked frames and volumes (PLUS "Reference").

A pose is the contact point (x_mm, y_mm) on the pad plus Z-Y-X Euler angles, with
R_P<-b = Rz(yaw)·Ry(pitch)·Rx(roll) (active rotations), i.e. the transpose of the project's
E_n^b = R_x(φ)·R_y(θ)·R_z(ψ) with the pad frame in the place of n. Because b's origin is the
contact point, tilting rotates the image plane about the contact point, and yaw about the
beam axis turns a short-axis view into a long-axis view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from husp.rotations import euler_zyx_to_matrix


@dataclass(frozen=True)
class ProbePose:
    """The probe's pose on the pad: contact point (mm) and Z-Y-X Euler angles (degrees)."""

    x_mm: float = 0.0
    y_mm: float = 0.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0

    def rotation(self) -> np.ndarray:
        """R_P<-b (3x3): columns are the probe axes x_b, y_b, z_b in the pad frame."""
        return euler_zyx_to_matrix(self.roll_deg, self.pitch_deg, self.yaw_deg)

    def matrix(self) -> np.ndarray:
        """T_P<-b (4x4): maps probe-frame points (mm) to pad-frame points (mm)."""
        t = np.eye(4)
        t[:3, :3] = self.rotation()
        t[:3, 3] = (self.x_mm, self.y_mm, 0.0)
        return t

    def as_dict(self) -> dict:
        return {
            "x_mm": self.x_mm,
            "y_mm": self.y_mm,
            "roll_deg": self.roll_deg,
            "pitch_deg": self.pitch_deg,
            "yaw_deg": self.yaw_deg,
        }


def image_to_probe_matrix(width_px: int, mm_per_px: float) -> np.ndarray:
    """T_b<-image for a rendered image of `width_px` columns: pixel (col, row, 0, 1) ->
    probe mm. Column axis along +y_b centred on the contact point, row axis along +z_b with
    row 0 at the skin."""
    t = np.zeros((4, 4))
    t[1, 0] = mm_per_px
    t[2, 1] = mm_per_px
    t[1, 3] = -(width_px - 1) / 2.0 * mm_per_px
    t[3, 3] = 1.0
    return t


def frame_probe_poses(image_to_pad: np.ndarray, width_px: int) -> tuple[np.ndarray, np.ndarray]:
    """The probe pose each tagged frame stands for, from its image->pad matrices (N,4,4).

    Contact point = the top-centre pixel ((W-1)/2, 0); y_b = the column direction, z_b =
    the row direction (orthonormalised), x_b = y_b × z_b. Returns (positions (N,3) mm,
    rotations (N,3,3) R_P<-b)."""
    m = np.asarray(image_to_pad, dtype=float)
    pos = m[:, :3, 0] * ((width_px - 1) / 2.0) + m[:, :3, 3]
    y = m[:, :3, 0] / np.linalg.norm(m[:, :3, 0], axis=1, keepdims=True)
    z = m[:, :3, 1] - np.sum(m[:, :3, 1] * y, axis=1, keepdims=True) * y
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    x = np.cross(y, z)
    return pos, np.stack([x, y, z], axis=2)


def invert_rigid(t: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform (rotation + translation)."""
    inv = np.eye(4)
    inv[:3, :3] = t[:3, :3].T
    inv[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return inv
