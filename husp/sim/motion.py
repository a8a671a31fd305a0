"""Motion profiles: the probe's attitude (roll φ, pitch θ, yaw ψ) and its pad position over
time, and the true body rates, specific force and magnetic field they imply.

Conventions (docs/simulator.md, common contract): n = NED, b = x forward, y right, z down;
Euler Z-Y-X, E_n^b = R_x(φ)·R_y(θ)·R_z(ψ) maps n-frame vectors into b (paper eq. 1–4).
A profile is any object with `duration` and `sample(t) -> MotionState`, evaluated
analytically at arbitrary times (so a sensor model can sample it at 1 kHz, with jitter, or at
shifted times when measuring lag).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from husp.rotations import body_rates, dcm_nb
from husp.sim.earth import SALAMANCA, Site


@dataclass
class MotionState:
    """The probe's state at times t (N,): Euler angles and their rates (rad, rad/s), and the
    position of the probe in n (m) with its velocity and acceleration."""

    t: np.ndarray
    euler: np.ndarray
    euler_rate: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray

    @classmethod
    def zeros(cls, t: np.ndarray) -> MotionState:
        z = np.zeros((len(t), 3))
        return cls(t, z.copy(), z.copy(), z.copy(), z.copy(), z.copy())

    def __add__(self, other: MotionState) -> MotionState:
        # Superposition: exact for positions, a small-angle approximation for angles.
        return MotionState(
            self.t,
            self.euler + other.euler,
            self.euler_rate + other.euler_rate,
            self.pos + other.pos,
            self.vel + other.vel,
            self.acc + other.acc,
        )


# --- what the sensing elements see ----------------------------------------------------


@dataclass
class Truth:
    """What ideal sensing elements see at times t, probe frame, SI: gyr (rad/s), acc
    (specific force, m/s²), mag (µT); with the true Euler angles and position."""

    t: np.ndarray
    euler: np.ndarray
    pos: np.ndarray
    gyr: np.ndarray
    acc: np.ndarray
    mag: np.ndarray


#: A magnetic environment: (t, pos_n, geomagnetic field_n) -> field_n, all (N, 3) µT.
FieldModel = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def truth(
    motion, t: np.ndarray, site: Site = SALAMANCA, magnetic: Sequence[FieldModel] = ()
) -> Truth:
    """True gyro, specific force and field in b at times t for a motion profile."""
    t = np.asarray(t, dtype=float)
    s = motion.sample(t)
    e = dcm_nb(s.euler)
    gyr = body_rates(s.euler, s.euler_rate)
    # The accelerometer senses specific force f = a − g, in b (at rest: −g·x, eq. 12).
    acc = np.einsum("nij,nj->ni", e, s.acc - site.gravity_ned)
    field_n = np.broadcast_to(site.field_ned, (len(t), 3)).copy()
    for model in magnetic:
        field_n = model(t, s.pos, field_n)
    mag = np.einsum("nij,nj->ni", e, field_n)
    return Truth(t, s.euler, s.pos, gyr, acc, mag)


# --- profiles --------------------------------------------------------------------------


def _trapezoid(distance: float, vmax: float, amax: float) -> tuple[float, float, float]:
    """(peak speed, acceleration time, total time) of a rest-to-rest trapezoidal move."""
    if distance <= 0:
        return 0.0, 0.0, 0.0
    if distance >= vmax * vmax / amax:
        ta = vmax / amax
        return vmax, ta, 2 * ta + (distance - vmax * ta) / vmax
    vp = np.sqrt(distance * amax)
    return vp, vp / amax, 2 * vp / amax


@dataclass
class Hold:
    """A period where the rig holds still: [t_start, t_end) at `euler` (rad)."""

    t_start: float
    t_end: float
    euler: np.ndarray


@dataclass
class ServoProfile:
    """The paper's servo rig (§3.1): one Euler angle driven through waypoints at a constant
    rate with holds between moves, the other two angles fixed (the probe otherwise level).
    Moves are trapezoidal in the angle (the servo's finite acceleration `accel_rad_s2`);
    the first hold (`lead_s`) is the rest period the noise variances are measured in."""

    axis: int  # 0 roll, 1 pitch, 2 yaw
    waypoints_rad: Sequence[float]  # first = start angle
    rate_rad_s: float
    hold_s: float = 10.0
    lead_s: float = 10.0
    accel_rad_s2: float = 5.0
    base_euler: Sequence[float] = (0.0, 0.0, 0.0)
    name: str = "servo"
    _segments: list = field(default_factory=list, init=False, repr=False)

    def __post_init__(self):
        t = 0.0
        wp = list(self.waypoints_rad)
        self._segments = [(t, t + self.lead_s, wp[0], wp[0], 0.0, 0.0)]
        t += self.lead_s
        for a, b in zip(wp[:-1], wp[1:], strict=True):
            vp, ta, tt = _trapezoid(abs(b - a), self.rate_rad_s, self.accel_rad_s2)
            self._segments.append((t, t + tt, a, b, vp, ta))
            t += tt
            self._segments.append((t, t + self.hold_s, b, b, 0.0, 0.0))
            t += self.hold_s
        self.duration = t

    def holds(self) -> list[Hold]:
        out = []
        for t0, t1, a, b, _, _ in self._segments:
            if a == b:
                e = np.array(self.base_euler, dtype=float)
                e[self.axis] = a
                out.append(Hold(t0, t1, e))
        return out

    def sample(self, t: np.ndarray) -> MotionState:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ang = np.full(t.shape, float(self.waypoints_rad[-1]))
        rate = np.zeros(t.shape)
        for t0, t1, a, b, vp, ta in self._segments:
            m = (t >= t0) & (t < t1) if t1 < self.duration else (t >= t0)
            if not m.any():
                continue
            if a == b:
                ang[m] = a
                continue
            sgn = np.sign(b - a)
            tau = t[m] - t0
            tt = t1 - t0
            amax = vp / ta
            s = np.where(
                tau < ta,
                0.5 * amax * tau**2,
                np.where(
                    tau < tt - ta,
                    0.5 * vp * ta + vp * (tau - ta),
                    abs(b - a) - 0.5 * amax * (tt - tau) ** 2,
                ),
            )
            v = np.where(tau < ta, amax * tau, np.where(tau < tt - ta, vp, amax * (tt - tau)))
            ang[m] = a + sgn * s
            rate[m] = sgn * v
        ang[t < 0] = self.waypoints_rad[0]
        rate[t < 0] = 0.0
        st = MotionState.zeros(t)
        st.euler[:] = np.asarray(self.base_euler, dtype=float)
        st.euler[:, self.axis] = ang
        st.euler_rate[:, self.axis] = rate
        return st


def servo_test(number: int) -> ServoProfile:
    """The paper's servo-rig tests (§3.1, figs. 5–7)."""
    d = np.radians
    if number == 1:
        return ServoProfile(2, d([75, 34, 75, -8, 75]), 0.3, name="test1")
    if number == 2:
        return ServoProfile(0, d([0, -40, 0, -80, 0]), 0.3, name="test2")
    if number == 3:
        return ServoProfile(1, d([0, 40, 0, 80, 0]), 0.6, name="test3")
    raise ValueError(f"no servo test {number} (have 1, 2, 3)")


@dataclass
class Static:
    """The probe held still at `euler` (rad) for `duration` s."""

    euler: Sequence[float] = (0.0, 0.0, 0.0)
    duration: float = 60.0
    name: str = "static"

    def sample(self, t: np.ndarray) -> MotionState:
        st = MotionState.zeros(np.atleast_1d(np.asarray(t, dtype=float)))
        st.euler[:] = np.asarray(self.euler, dtype=float)
        return st


class KeyframeMotion:
    """Smooth motion through keyframes: times (K,), Euler angles (K, 3) in degrees and the
    pad position (K, 2) x (north), y (east) in mm, interpolated by clamped cubic splines
    (zero velocity at both ends). Position z (down) stays 0: the probe is on the pad."""

    def __init__(self, t_keys, euler_deg_keys, xy_mm_keys=None, name="keyframes"):
        # here, not at the top: the virtual probe's feeder process imports this module
        # for truth/stream lines only and must start fast (scipy takes a second or more)
        from scipy.interpolate import CubicSpline

        self.name = name
        t_keys = np.asarray(t_keys, dtype=float)
        self.duration = float(t_keys[-1])
        self._ang = CubicSpline(t_keys, np.radians(euler_deg_keys), bc_type="clamped")
        xy = np.zeros((len(t_keys), 2)) if xy_mm_keys is None else np.asarray(xy_mm_keys)
        self._pos = CubicSpline(t_keys, xy / 1000.0, bc_type="clamped")

    def sample(self, t: np.ndarray) -> MotionState:
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        st = MotionState.zeros(t)
        st.euler[:] = self._ang(t)
        st.euler_rate[:] = self._ang(t, 1)
        st.pos[:, :2] = self._pos(t)
        st.vel[:, :2] = self._pos(t, 1)
        st.acc[:, :2] = self._pos(t, 2)
        return st


class Superposed:
    """A base motion plus additive perturbations (tremor, tapping: husp.sim.disturbances)."""

    def __init__(self, base, *extras, name=None):
        self.base, self.extras = base, extras
        self.duration = base.duration
        self.name = name or getattr(base, "name", "motion")

    def sample(self, t: np.ndarray) -> MotionState:
        st = self.base.sample(t)
        for e in self.extras:
            st = st + e.sample(st.t)
        return st

    def holds(self) -> list[Hold]:
        return self.base.holds() if hasattr(self.base, "holds") else []
