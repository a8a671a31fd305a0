"""The MPU-9150 sensor model: what the chip's registers (and a host reading them at a given
rate) deliver for a motion.

Signal chain per gyro/accel axis, run at the chip's 1 kHz internal rate:
  truth → + bias (constant + random-walk drift) → + white noise (datasheet density)
  → digital low-pass filter (DLPF_CFG: datasheet bandwidth and delay)
  → ADC quantisation and saturation at the full-scale range (int16)
  → a host sample: the average over its read interval (or the latest register value),
    stamped at the interval's MIDDLE (where an average belongs).
The AK8975 magnetometer is sampled: soft/hard iron + bias + noise, 0.3 µT/LSB, 13-bit range.

Sources (docs/simulator.md has the table): InvenSense PS-MPU-9150A-00 rev 4.3 §6.1–6.3
(noise densities, ZRO and zero-g tolerances, full-scale ranges, sensitivities), the
MPU-6000/6050/9150 register map §4.3 (DLPF_CFG bandwidth and delay table), AKM MS1187-E-02
(AK8975: 0.3 µT/LSB, −4096..4095, ±1229 µT).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from husp.sim.earth import SALAMANCA, Site
from husp.sim.motion import FieldModel, Truth, truth

STANDARD_G = 9.80665  # the "g" of the datasheet's g and µg units

#: DLPF_CFG → (accel bandwidth Hz, accel delay s, gyro bandwidth Hz, gyro delay s); register
#: map rev 4.2 §4.3. CFG 0 runs the gyro at 8 kHz on the chip; the model runs 1 kHz always.
DLPF_TABLE = {
    0: (260.0, 0.0e-3, 256.0, 0.98e-3),
    1: (184.0, 2.0e-3, 188.0, 1.9e-3),
    2: (94.0, 3.0e-3, 98.0, 2.8e-3),
    3: (44.0, 4.9e-3, 42.0, 4.8e-3),
    4: (21.0, 8.5e-3, 20.0, 8.3e-3),
    5: (10.0, 13.8e-3, 10.0, 13.4e-3),
    6: (5.0, 19.0e-3, 5.0, 18.6e-3),
}

GYRO_FS_DPS = (250, 500, 1000, 2000)
ACCEL_FS_G = (2, 4, 8, 16)
MAG_LSB_UT = 0.3  # AK8975 sensitivity, µT per LSB
MAG_MAX_COUNT = 4095  # AK8975 data range −4096..4095 (±1229 µT)


@dataclass
class Mpu9150Config:
    """Parameters of the sensor model; defaults are the datasheet's noise levels with the
    residual biases of a calibrated sensor (see `uncalibrated()` for raw tolerances)."""

    gyro_fs_dps: int = 250
    accel_fs_g: int = 2
    dlpf_cfg: int = 3
    internal_rate_hz: float = 1000.0
    #: White-noise densities: gyro 0.005 °/s/√Hz, accel 400 µg/√Hz (PS-MPU-9150A §6.1/6.2).
    gyro_noise_density: float = float(np.radians(0.005))
    accel_noise_density: float = 400e-6 * STANDARD_G
    #: AK8975 rms noise per axis per measurement, µT. ASSUMED (≈2 LSB): no figure found in
    #: the AK8975 datasheet text we could read; see docs/simulator.md.
    mag_noise_ut: float = 0.6
    #: Constant bias drawn per axis from N(0, std) unless given explicitly (rad/s, m/s², µT):
    #: the residuals after calibration (assumed). The magnetometer's default is 0: its hard
    #: and soft iron are explicit parameters below, taken as calibrated away.
    gyro_bias_std: float = float(np.radians(0.01))
    accel_bias_std: float = 0.01
    mag_bias_std: float = 0.0
    gyro_bias: Sequence[float] | None = None
    accel_bias: Sequence[float] | None = None
    #: Bias drift as a random walk: rad/s/√s and m/s²/√s (assumed MEMS-class values).
    gyro_drift: float = float(np.radians(0.001))
    accel_drift: float = 2e-4
    #: Hard iron (µT) and soft iron (3×3) of the probe's own magnetic environment (b frame).
    mag_hard_iron: Sequence[float] = (0.0, 0.0, 0.0)
    mag_soft_iron: Sequence[Sequence[float]] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    #: Host read-time jitter (std, s); the host stamps the times it actually read.
    jitter_std_s: float = 1e-3
    #: When the magnetometer measures, relative to the sample's stamp (s).
    mag_time_offset_s: float = 0.0
    #: Average gyro/accel over each read interval (True) or take the latest register value.
    average: bool = True
    quantise: bool = True
    noise: bool = True
    #: "calibrated": constant biases from the *_bias_std above; "uncalibrated": datasheet
    #: tolerances (see `uncalibrated()`).
    bias_model: str = "calibrated"

    @classmethod
    def ideal(cls, **kw) -> Mpu9150Config:
        """No noise, bias, drift or jitter (quantisation/DLPF still as configured)."""
        base = dict(
            noise=False,
            gyro_bias_std=0.0,
            accel_bias_std=0.0,
            mag_bias_std=0.0,
            gyro_drift=0.0,
            accel_drift=0.0,
            jitter_std_s=0.0,
        )
        base.update(kw)
        return cls(**base)

    @classmethod
    def uncalibrated(cls, **kw) -> Mpu9150Config:
        """Raw-chip offsets at the datasheet's limits, drawn uniformly: gyro ZRO ±20 °/s,
        accel zero-g ±80 mg (x, y) and ±150 mg (z), PS-MPU-9150A §6.1/6.2."""
        return cls(bias_model="uncalibrated", **kw)

    # --- derived ---
    @property
    def gyro_lsb(self) -> float:
        return float(np.radians(self.gyro_fs_dps) / 32768.0)

    @property
    def accel_lsb(self) -> float:
        return self.accel_fs_g * STANDARD_G / 32768.0

    def dlpf(self) -> tuple[float, float, float, float]:
        if self.dlpf_cfg not in DLPF_TABLE:
            raise ValueError(f"DLPF_CFG must be 0..6, got {self.dlpf_cfg}")
        return DLPF_TABLE[self.dlpf_cfg]

    def validate(self) -> None:
        if self.gyro_fs_dps not in GYRO_FS_DPS:
            raise ValueError(f"gyro full scale must be one of {GYRO_FS_DPS} °/s")
        if self.accel_fs_g not in ACCEL_FS_G:
            raise ValueError(f"accel full scale must be one of {ACCEL_FS_G} g")
        self.dlpf()


@dataclass
class ImuSamples:
    """Host samples: stamps t (N,) s and their differences dt (N,), probe-frame gyr (rad/s),
    acc (m/s²), mag (µT) (N, 3); t_mag (N,) when each magnetometer value was measured;
    per-sensor saturation flags (N,); the truth at the stamps (mag truth at t_mag) and the
    true gyro bias (N, 3)."""

    t: np.ndarray
    dt: np.ndarray
    gyr: np.ndarray
    acc: np.ndarray
    mag: np.ndarray
    t_mag: np.ndarray
    gyr_saturated: np.ndarray
    acc_saturated: np.ndarray
    mag_saturated: np.ndarray
    truth: Truth
    mag_truth: np.ndarray
    gyro_bias: np.ndarray
    rate_hz: float
    config: Mpu9150Config = field(repr=False)

    def window(self, t0: float, t1: float) -> np.ndarray:
        """Boolean mask of the samples stamped in [t0, t1)."""
        return (self.t >= t0) & (self.t < t1)


def dlpf_coefficients(bandwidth_hz: float, delay_s: float, fs: float):
    """The DLPF as a first-order low-pass plus a pure delay, matching the datasheet's
    bandwidth and delay together where the delay allows (delay ≥ 1/(2π·bw)); for the narrow
    settings (10, 5 Hz), whose datasheet delay is shorter than any first-order filter of
    that bandwidth, the pole is placed to match the delay (bandwidth then 12 / 8.6 Hz).
    Returns (b, a, pure_delay_s)."""
    tau = 1.0 / (2 * np.pi * bandwidth_hz)
    if delay_s >= tau:
        fc = bandwidth_hz
    else:
        # (DLPF_CFG 0's accel: 0 ms in the table; the 260 Hz pole itself gives 0.6 ms.)
        fc = 1.0 / (2 * np.pi * delay_s) if delay_s > 0 else bandwidth_hz
    b, a = signal.butter(1, min(fc, 0.45 * fs), fs=fs)
    # The digital filter's own DC group delay, (1 + z⁻¹)/(1 − p·z⁻¹): 0.5 + p/(1 − p) samples.
    p = -a[1]
    own = (0.5 + p / (1 - p)) / fs
    return b, a, max(delay_s - own, 0.0)


def apply_dlpf(x: np.ndarray, bandwidth_hz: float, delay_s: float, fs: float) -> np.ndarray:
    """Filter x (N, 3) sampled at fs, starting from steady state on x[0]."""
    b, a, pure = dlpf_coefficients(bandwidth_hz, delay_s, fs)
    zi = signal.lfilter_zi(b, a)[:, None] * x[0][None, :]
    y, _ = signal.lfilter(b, a, x, axis=0, zi=zi)
    return _delay_samples(y, pure * fs) if pure > 0 else y


def _delay_samples(y: np.ndarray, shift: float) -> np.ndarray:
    """y delayed by `shift` samples (fractional, linear interpolation, edge held)."""
    k = int(np.floor(shift))
    frac = shift - k
    n = len(y)
    pad = np.concatenate([np.repeat(y[:1], k + 1, axis=0), y], axis=0)
    # pad[j] = y[j − k − 1]; y_d[i] = (1 − frac)·y[i − k] + frac·y[i − k − 1]
    return (1 - frac) * pad[1 : n + 1] + frac * pad[0:n]


def _quantise(x: np.ndarray, lsb: float, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    counts = np.rint(x / lsb)
    sat = (counts < lo) | (counts > hi)
    return np.clip(counts, lo, hi) * lsb, sat


def _any_in(flags: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Whether any flag is set in each interval [idx[k-1], idx[k])."""
    c = np.concatenate([[0], np.cumsum(flags)])
    return (c[idx[1:]] - c[idx[:-1]]) > 0


def _biases(cfg: Mpu9150Config, rng: np.random.Generator):
    if cfg.bias_model == "uncalibrated":
        gb = np.radians(rng.uniform(-20, 20, 3))
        ab = rng.uniform(-1, 1, 3) * np.array([0.080, 0.080, 0.150]) * STANDARD_G
    else:
        gb = rng.normal(0.0, cfg.gyro_bias_std, 3)
        ab = rng.normal(0.0, cfg.accel_bias_std, 3)
    mb = rng.normal(0.0, cfg.mag_bias_std, 3)
    if cfg.gyro_bias is not None:
        gb = np.asarray(cfg.gyro_bias, dtype=float)
    if cfg.accel_bias is not None:
        ab = np.asarray(cfg.accel_bias, dtype=float)
    return gb, ab, mb


class Mpu9150Model:
    """The sensor model; `simulate(motion, rate_hz, seed)` gives ImuSamples."""

    def __init__(
        self,
        config: Mpu9150Config | None = None,
        site: Site = SALAMANCA,
        magnetic: Sequence[FieldModel] = (),
    ):
        self.config = config or Mpu9150Config()
        self.config.validate()
        self.site = site
        self.magnetic = tuple(magnetic)

    def simulate(
        self, motion, rate_hz: float, seed: int = 0, duration: float | None = None
    ) -> ImuSamples:
        cfg = self.config
        rng = np.random.default_rng(seed)
        fs = cfg.internal_rate_hz
        total = float(motion.duration if duration is None else duration)
        n = int(np.floor(total * rate_hz + 1e-9))
        if n < 2:
            raise ValueError("duration too short for two samples")
        period = 1.0 / rate_hz
        t_read = np.arange(n + 1) * period
        if cfg.jitter_std_s > 0:
            jit = rng.normal(0.0, cfg.jitter_std_s, n + 1)
            t_read = t_read + np.clip(jit, -0.4 * period, 0.4 * period)
        t_read[0] = max(t_read[0], 0.0)

        # The chip's internal 1 kHz stream, with a pre-roll that lets the DLPF settle.
        preroll = 0.25
        i0 = int(np.floor(-preroll * fs))
        i1 = int(np.ceil(t_read[-1] * fs)) + 2
        ti = np.arange(i0, i1) / fs
        tr = truth(motion, ti, self.site, self.magnetic)
        gb0, ab0, mb = _biases(cfg, rng)
        gbias = gb0 + np.cumsum(rng.normal(0.0, cfg.gyro_drift / np.sqrt(fs), ti.shape + (3,)), 0)
        abias = ab0 + np.cumsum(rng.normal(0.0, cfg.accel_drift / np.sqrt(fs), ti.shape + (3,)), 0)
        gyr = tr.gyr + gbias
        acc = tr.acc + abias
        if cfg.noise:
            # White noise of one-sided density D sampled at fs: σ = D·√(fs/2).
            gyr = gyr + rng.normal(0.0, cfg.gyro_noise_density * np.sqrt(fs / 2), gyr.shape)
            acc = acc + rng.normal(0.0, cfg.accel_noise_density * np.sqrt(fs / 2), acc.shape)
        abw, adel, gbw, gdel = cfg.dlpf()
        gyr = apply_dlpf(gyr, gbw, gdel, fs)
        acc = apply_dlpf(acc, abw, adel, fs)
        gsat = np.zeros(len(ti), bool)
        asat = np.zeros(len(ti), bool)
        if cfg.quantise:
            gyr, gs = _quantise(gyr, cfg.gyro_lsb, -32768, 32767)
            acc, as_ = _quantise(acc, cfg.accel_lsb, -32768, 32767)
            gsat, asat = gs.any(1), as_.any(1)

        if cfg.average:
            # Mean of the internal samples in [t_read[k-1], t_read[k]), stamped mid-interval.
            idx = np.searchsorted(ti, t_read, side="left")
            cg = np.concatenate([np.zeros((1, 3)), np.cumsum(gyr, 0)])
            ca = np.concatenate([np.zeros((1, 3)), np.cumsum(acc, 0)])
            cnt = np.maximum(idx[1:] - idx[:-1], 1)[:, None]
            g_out = (cg[idx[1:]] - cg[idx[:-1]]) / cnt
            a_out = (ca[idx[1:]] - ca[idx[:-1]]) / cnt
            gs_out = _any_in(gsat, idx)
            as_out = _any_in(asat, idx)
            t = 0.5 * (t_read[1:] + t_read[:-1])
            b_out = gbias[np.clip(np.searchsorted(ti, t), 0, len(ti) - 1)]
        else:
            # The latest register value at each read.
            j = np.clip(np.searchsorted(ti, t_read[1:], side="right") - 1, 0, len(ti) - 1)
            g_out, a_out, gs_out, as_out = gyr[j], acc[j], gsat[j], asat[j]
            t = t_read[1:]
            b_out = gbias[j]

        # The magnetometer: one measurement per sample at t_mag.
        t_mag = t + cfg.mag_time_offset_s
        trm = truth(motion, t_mag, self.site, self.magnetic)
        soft = np.asarray(cfg.mag_soft_iron, dtype=float)
        mag = trm.mag @ soft.T + np.asarray(cfg.mag_hard_iron, dtype=float) + mb
        if cfg.noise:
            mag = mag + rng.normal(0.0, cfg.mag_noise_ut, mag.shape)
        msat = np.zeros(len(t), bool)
        if cfg.quantise:
            mag, ms = _quantise(mag, MAG_LSB_UT, -MAG_MAX_COUNT - 1, MAG_MAX_COUNT)
            msat = ms.any(1)

        dt = np.diff(t, prepend=t[0] - period)
        return ImuSamples(
            t=t,
            dt=dt,
            gyr=g_out,
            acc=a_out,
            mag=mag,
            t_mag=t_mag,
            gyr_saturated=gs_out,
            acc_saturated=as_out,
            mag_saturated=msat,
            truth=truth(motion, t, self.site, self.magnetic),
            mag_truth=trm.mag,
            gyro_bias=b_out,
            rate_hz=rate_hz,
            config=cfg,
        )
