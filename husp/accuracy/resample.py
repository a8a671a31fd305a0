"""The streams a filter is run on: BROAD's native rate, or a lower rate made the way the
MPU-9150's digital low-pass makes it.

A lower-rate sample k covers the interval [k·T, (k+1)·T) of the native recording (T = 1/rate):
gyroscope and accelerometer are the average of the native samples in it (the DLPF's
averaging), the magnetometer is sampled once (the AK8975 takes a single measurement), at the
native sample nearest the interval's middle, and the sample is time-stamped at the middle.

Where the estimate is compared. A filter that has processed sample k has integrated that
sample's gyroscope over the whole interval, so its estimate is the attitude at the interval's
END, t_k + T/2 (at 30 Hz 16.7 ms after the stamp). The reference is slerped there. Comparing
it with the reference at the stamp instead is half a period off: on BROAD at 30 Hz that adds
0.6° of inclination and 0.5° of total error to VQF's undisturbed average and misses the
anchor (2.6° / 5.0°), which the interval end reproduces — see docs/accuracy.md.
At the native rate the estimate after sample i is compared with reference sample i (BROAD's
own protocol).
"""

from dataclasses import dataclass

import numpy as np

from husp.accuracy.broad import Trial
from husp.rotations import slerp

NATIVE = "native"
EVAL_AT = ("end", "middle")


@dataclass(frozen=True)
class Stream:
    """What a filter gets (gyr, acc, mag at a fixed dt) and what its output is judged against:
    ref[k] and movement[k] belong to the estimate after sample k."""

    trial: str
    rate_label: str  # "native", "30", "100"
    rate: float  # Hz
    t: np.ndarray  # (K,) s, the sample stamps (interval middles; native: i / rate)
    t_eval: np.ndarray  # (K,) s, the time the estimate after sample k is compared at
    gyr: np.ndarray  # (K, 3) rad/s, IMU frame
    acc: np.ndarray  # (K, 3) m/s²
    mag: np.ndarray  # (K, 3) µT
    ref: np.ndarray  # (K, 4) IMU -> ENU at t_eval (NaN where the optical reference is lost)
    movement: np.ndarray  # (K,) bool at t_eval

    @property
    def dt(self) -> float:
        return 1.0 / self.rate

    def __len__(self) -> int:
        return len(self.gyr)


def interval_index(n_native: int, native_rate: float, rate: float) -> tuple[np.ndarray, int]:
    """For each native sample the index of the rate-interval it falls in, and the number K of
    complete intervals; samples after the last complete interval get index K (dropped)."""
    if rate >= native_rate:
        raise ValueError(f"rate {rate} Hz is not below the native {native_rate} Hz")
    # a native sample exactly on a boundary (rounding aside) starts the next interval
    idx = np.floor(np.arange(n_native) * (rate / native_rate) + 1e-9).astype(np.int64)
    k = int(np.floor(n_native * rate / native_rate + 1e-9))
    return np.minimum(idx, k), k


def interval_average(x: np.ndarray, idx: np.ndarray, k: int) -> np.ndarray:
    """Mean of the rows of x (N, d) over each interval 0..k-1 (idx from interval_index)."""
    keep = idx < k
    counts = np.bincount(idx[keep], minlength=k).astype(float)
    if np.any(counts == 0):
        raise ValueError("an interval holds no native sample (rate too close to the native)")
    cols = [np.bincount(idx[keep], weights=x[keep, j], minlength=k) for j in range(x.shape[1])]
    return np.stack(cols, axis=1) / counts[:, None]


def reference_at(trial: Trial, t: np.ndarray) -> np.ndarray:
    """The optical reference slerped at times t (s); NaN where a neighbour sample is NaN or
    t lies outside the recording."""
    n = len(trial)
    pos = np.asarray(t, dtype=float) * trial.rate
    i0 = np.floor(pos).astype(np.int64)
    inside = (i0 >= 0) & (i0 < n - 1)
    i0c = np.clip(i0, 0, n - 2)
    u = np.clip(pos - i0c, 0.0, 1.0)
    q = slerp(trial.quat[i0c], trial.quat[i0c + 1], u)
    exact = np.isclose(pos, np.round(pos), atol=1e-9) & (np.round(pos) >= 0) & (np.round(pos) < n)
    q[exact] = trial.quat[np.round(pos[exact]).astype(np.int64)]
    q[~inside & ~exact] = np.nan
    return q


def nearest_index(trial: Trial, t: np.ndarray) -> np.ndarray:
    return np.clip(np.round(np.asarray(t) * trial.rate).astype(np.int64), 0, len(trial) - 1)


def make_stream(trial: Trial, rate_label: str, eval_at: str = "end") -> Stream:
    """The stream at rate_label: 'native' or a rate in Hz ('30', '100')."""
    if eval_at not in EVAL_AT:
        raise ValueError(f"eval_at must be one of {EVAL_AT}")
    if rate_label == NATIVE:
        t = np.arange(len(trial)) / trial.rate
        return Stream(
            trial=trial.name,
            rate_label=NATIVE,
            rate=trial.rate,
            t=t,
            t_eval=t,
            gyr=trial.gyr,
            acc=trial.acc,
            mag=trial.mag,
            ref=trial.quat,
            movement=trial.movement,
        )
    rate = float(rate_label)
    idx, k = interval_index(len(trial), trial.rate, rate)
    period = 1.0 / rate
    t = (np.arange(k) + 0.5) * period
    t_eval = t + (0.5 * period if eval_at == "end" else 0.0)
    return Stream(
        trial=trial.name,
        rate_label=rate_label,
        rate=rate,
        t=t,
        t_eval=t_eval,
        gyr=interval_average(trial.gyr, idx, k),
        acc=interval_average(trial.acc, idx, k),
        mag=trial.mag[nearest_index(trial, t)],
        ref=reference_at(trial, t_eval),
        movement=trial.movement[nearest_index(trial, t_eval)],
    )
