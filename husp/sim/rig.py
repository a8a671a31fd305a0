"""The paper's servo-rig validation (§3.1, figs. 5–7) reproduced in simulation, with the
REAL C dual EKF through husp.fusion, and the yaw-gyro-bias experiment.

For each test: simulate the MPU-9150 at the host rate (30 Hz), set the filter's noise
covariances by the paper's rest-variance method (the variance of each input during the
first hold, the rig at rest), run the filter over the recording, and measure: RMSE per
angle, steady-state error in each hold, estimate noise in the holds against the
accelerometer/magnetometer angles, and the lag that best aligns estimate and truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from husp.rotations import wrap_rad
from husp.sim.angles import accel_mag_angles
from husp.sim.earth import SALAMANCA
from husp.sim.motion import Hold, Static, servo_test
from husp.sim.mpu9150 import ImuSamples, Mpu9150Config, Mpu9150Model

#: Settling time after the start of a hold before its steady state is measured (s).
SETTLE_S = 2.0
ANGLES = ("roll", "pitch", "yaw")


@dataclass
class HoldStats:
    t_start: float
    t_end: float
    target_deg: np.ndarray
    error_deg: np.ndarray  # mean estimate − truth over the settled hold, per angle
    est_std_deg: np.ndarray  # noise of the estimate
    raw_std_deg: np.ndarray  # noise of the accel/mag angles


@dataclass
class RigResult:
    name: str
    axis: int
    samples: ImuSamples
    euler: np.ndarray  # estimate (N, 3) rad
    bias: np.ndarray  # yaw-rate bias estimate (N,) rad/s
    flags: np.ndarray
    raw: np.ndarray  # accel/mag angles (N, 3) rad
    holds: list[HoldStats]
    rmse_deg: np.ndarray
    lag_s: np.ndarray  # per angle; NaN where that angle does not move
    params: object = field(repr=False, default=None)

    @property
    def error(self) -> np.ndarray:
        return wrap_rad(self.euler - self.samples.truth.euler)

    @property
    def max_hold_error_deg(self) -> np.ndarray:
        return np.max([np.abs(h.error_deg) for h in self.holds], axis=0)

    @property
    def est_noise_deg(self) -> np.ndarray:
        """RMS over the holds of the estimate's standard deviation, per angle."""
        return np.sqrt(np.mean([h.est_std_deg**2 for h in self.holds], axis=0))

    @property
    def raw_noise_deg(self) -> np.ndarray:
        return np.sqrt(np.mean([h.raw_std_deg**2 for h in self.holds], axis=0))

    @property
    def noise_ratio(self) -> np.ndarray:
        return self.raw_noise_deg / self.est_noise_deg


# --- the filter ----------------------------------------------------------------------


def filter_params(
    s: ImuSamples,
    rest: tuple[float, float],
    variant: str = "paper",
    learn_s: float | None = 1.0,
):
    """FusionParams by the paper's method: per-axis noise variances of the inputs measured
    during a rest period (husp_fusion_noise_from_rest, in C); gravity of the site; the
    reference field H_n learnt at start-up over the first `learn_s` seconds of the rest (no
    heading correction meanwhile, so kept short), or with `learn_s=None` the site's
    configured field (WMM, husp.sim.earth)."""
    from husp.fusion import FusionParams

    m = s.window(*rest)
    p = FusionParams(variant=variant).with_rest_noise(s.gyr[m], s.acc[m], s.mag[m])
    p.gravity = SALAMANCA.gravity
    p.ref_field = tuple(float(v) for v in SALAMANCA.field_ned)
    # Learn from the start sample and the next samples of the rest period.
    learn = s.window(rest[0], rest[0] + learn_s) if learn_s else np.zeros(0, bool)
    p.learn_ref_samples = max(int(np.count_nonzero(learn)) - 1, 0)
    return p


def run_filter(s: ImuSamples, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The C dual EKF over the whole recording: (euler (N,3), yaw-rate bias (N,), flags)."""
    from husp.fusion import run_recording

    r = run_recording(s.gyr, s.acc, s.mag, s.dt, params)
    return np.asarray(r.euler), np.asarray(r.bias), np.asarray(r.flags)


# --- measurements --------------------------------------------------------------------


def _detrended(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """y (N, 3) minus its least-squares quadratic in t."""
    tt = t - t.mean()
    a = np.stack([np.ones_like(tt), tt, tt**2], axis=1)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    return y - a @ coef


def hold_stats(
    s: ImuSamples, euler: np.ndarray, raw: np.ndarray, holds: list[Hold]
) -> list[HoldStats]:
    out = []
    for h in holds:
        m = s.window(h.t_start + SETTLE_S, h.t_end)
        err = wrap_rad(euler[m] - s.truth.euler[m])
        # Noise: the deviation from a quadratic trend over the settled hold, so that the
        # filter's slow convergence after a move (part of the error, above) is not counted
        # as noise; the same for the accel/mag angles. Yaw unwrapped about the hold.
        est_dev = _detrended(s.t[m], wrap_rad(euler[m] - euler[m][len(euler[m]) // 2]))
        raw_dev = _detrended(s.t[m], wrap_rad(raw[m] - raw[m][len(raw[m]) // 2]))
        out.append(
            HoldStats(
                h.t_start,
                h.t_end,
                np.degrees(h.euler),
                np.degrees(err.mean(0)),
                np.degrees(est_dev.std(0)),
                np.degrees(raw_dev.std(0)),
            )
        )
    return out


def best_lag(s: ImuSamples, euler: np.ndarray, motion, axis: int, span=0.2) -> float:
    """The shift τ (s) minimising Σ (ψ̂(t) − ψ(t − τ) − c_j)² over the samples around each
    move j, with the truth evaluated continuously (so τ resolves well below one sample
    period) and a constant c_j per move window (so a steady offset — reported separately as
    the hold error — is not mistaken for a shift). Positive: the estimate lags the truth."""
    rate = np.abs(motion.sample(s.t).euler_rate[:, axis])
    moving = rate > 0.05 * rate.max()
    # Each move and half a second either side: a lag shows at the start and stop of a move.
    near = np.convolve(moving, np.ones(int(s.rate_hz) + 1), "same") > 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], near.astype(int), [0]])))
    windows = [np.arange(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]

    def cost(tau: float) -> float:
        total = 0.0
        for w in windows:
            r = wrap_rad(euler[w, axis] - motion.sample(s.t[w] - tau).euler[:, axis])
            total += float(np.sum((r - r.mean()) ** 2))
        return total

    grid = np.linspace(-span, span, 161)
    c = [cost(g) for g in grid]
    k = int(np.argmin(c))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    return float(minimize_scalar(cost, bounds=(lo, hi), method="bounded").x)


def run_rig_test(
    number: int,
    seed: int = 1,
    rate_hz: float = 30.0,
    config: Mpu9150Config | None = None,
    variant: str = "paper",
    params_mode: str = "rest",
) -> RigResult:
    """Simulate servo test 1, 2 or 3, run the filter, measure. `params_mode` "rest": noise
    variances by the rest-variance method (filter_params); "defaults": the filter's
    documented defaults as they are (husp_fusion_default_params)."""
    prof = servo_test(number)
    s = Mpu9150Model(config or Mpu9150Config()).simulate(prof, rate_hz, seed)
    if params_mode == "rest":
        params = filter_params(s, (0.0, prof.lead_s), variant)
    elif params_mode == "defaults":
        from husp.fusion import FusionParams

        params = FusionParams(variant=variant)
    else:
        raise ValueError(f"params_mode must be 'rest' or 'defaults', not {params_mode!r}")
    euler, bias, flags = run_filter(s, params)
    raw = accel_mag_angles(s.acc, s.mag, SALAMANCA.field_ned)
    err = wrap_rad(euler - s.truth.euler)
    lag = np.full(3, np.nan)
    lag[prof.axis] = best_lag(s, euler, prof, prof.axis)
    return RigResult(
        name=prof.name,
        axis=prof.axis,
        samples=s,
        euler=euler,
        bias=bias,
        flags=flags,
        raw=raw,
        holds=hold_stats(s, euler, raw, prof.holds()),
        rmse_deg=np.degrees(np.sqrt(np.mean(err**2, axis=0))),
        lag_s=lag,
        params=params,
    )


# --- the bias experiment -------------------------------------------------------------


@dataclass
class BiasResult:
    samples: ImuSamples
    euler: np.ndarray
    bias: np.ndarray
    true_bias: np.ndarray  # the gyro's z bias (N,) rad/s — the yaw-rate bias when level
    t_eval: float
    bias_error_dps: float  # |b̂ − b| at t_eval
    max_yaw_error_deg: float  # over [1 s, t_eval]
    params: object = field(repr=False, default=None)


BIAS_DPS = 1.0


def run_bias_experiment(
    seed: int = 1, rate_hz: float = 30.0, t_eval: float = 60.0, yaw_deg: float = 30.0
) -> BiasResult:
    """A yaw-axis gyro bias of 1 °/s on a probe held level: the Heading EKF must estimate it
    (within 0.05 °/s after 60 s) while holding yaw (within 1°). The noise covariances come
    from a rest period of the same sensor with the bias removed (a calibrated start)."""
    motion = Static(euler=(0.0, 0.0, np.radians(yaw_deg)), duration=t_eval + 5.0)
    cfg = Mpu9150Config(gyro_bias=[0.0, 0.0, np.radians(BIAS_DPS)])
    s = Mpu9150Model(cfg).simulate(motion, rate_hz, seed)
    # The configured site field: learning it would leave the yaw uncorrected (and the bias
    # drifting it) for the whole learning period.
    params = filter_params(s, (0.0, 10.0), learn_s=None)
    euler, bias, _ = run_filter(s, params)
    k = int(np.searchsorted(s.t, t_eval))
    err = wrap_rad(euler[:, 2] - s.truth.euler[:, 2])
    m = (s.t >= 1.0) & (s.t <= t_eval)
    return BiasResult(
        samples=s,
        euler=euler,
        bias=bias,
        true_bias=s.gyro_bias[:, 2],
        t_eval=t_eval,
        bias_error_dps=float(np.degrees(abs(bias[k] - s.gyro_bias[k, 2]))),
        max_yaw_error_deg=float(np.degrees(np.max(np.abs(err[m])))),
        params=params,
    )


# --- disturbance scenarios (information, no criterion) -------------------------------


@dataclass
class ScenarioResult:
    name: str
    description: str
    max_error_deg: np.ndarray  # estimate, per angle, after the 2 s rest at the start
    max_raw_error_deg: np.ndarray  # accel/mag angles
    rmse_deg: np.ndarray
    mag_rejected: int  # samples the filter flagged MAG_REJECTED
    acc_rejected: int


def run_scenario(name: str, seed: int = 1, rate_hz: float = 30.0) -> ScenarioResult:
    """A named scenario (husp.sim.scenarios) through the filter: how far disturbances
    (magnet, steel table, tapping, tremor) push the estimate. Noise variances from the
    scenario's first 2 s (every scenario starts at rest)."""
    from husp.fusion import Flag
    from husp.sim.scenarios import scenario

    sc = scenario(name)
    s = Mpu9150Model(magnetic=sc.magnetic).simulate(sc.motion, rate_hz, seed)
    params = filter_params(s, (0.0, 2.0))
    euler, _, flags = run_filter(s, params)
    m = s.t > 2.0
    err = np.degrees(np.abs(wrap_rad(euler - s.truth.euler)))[m]
    raw = np.degrees(np.abs(wrap_rad(accel_mag_angles(s.acc, s.mag) - s.truth.euler)))[m]
    return ScenarioResult(
        name=name,
        description=sc.description,
        max_error_deg=err.max(0),
        max_raw_error_deg=raw.max(0),
        rmse_deg=np.sqrt(np.mean(err**2, axis=0)),
        mag_rejected=int(np.count_nonzero(flags & int(Flag.MAG_REJECTED))),
        acc_rejected=int(np.count_nonzero(flags & int(Flag.ACC_REJECTED))),
    )
