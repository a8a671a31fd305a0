"""The filters the accuracy benchmark runs: ours (through husp.fusion, the C core) and the
peers people would pick instead, each with its documented parameters.

Every filter gets the same start (BROAD's protocol): the first sample's accelerometer and
magnetometer. Filters that take an initial quaternion get the TRIAD attitude of that sample
(frames.quat_from_acc_mag_enu); VQF initialises itself from its first samples; Fusion gets the
same quaternion and keeps its own start-up ramp. Each filter returns q(IMU -> ENU) per
sample and the time its own run took.

Parameters and where they come from:
- vqf: VQF (D. Laidig, T. Seel, "VQF: Highly accurate IMU orientation estimation with bias
  estimation and magnetic disturbance rejection", Information Fusion 91, 2023), PyPI `vqf`,
  `VQF(Ts)` with its default parameters (tauAcc 3 s, tauMag 9 s, bias estimation, rest
  detection and magnetic disturbance rejection on), 9D output `quat9D`.
- fusion: x-io Fusion (PyPI `imufusion`), the settings its README calls appropriate for
  most applications: gain 0.5, gyroscope range from the datasheet (BROAD's myon aktos-t:
  ±2000 °/s), acceleration and magnetic rejection 10°, recovery trigger period 5 s
  (imufusion ≥ 1.3: `rejection_timeout`, in seconds); with the gyroscope offset (bias)
  algorithm the README says to use with it. Run in its NWU convention (its ENU
  convention returns a heading 90° off in imufusion 1.3.3: see tests) and rotated to ENU.
- madgwick: ahrs.filters.Madgwick (PyPI `ahrs`), β = 0.041, the package's MARG default
  (Madgwick's report: β = √(3/4)·ω̃β with the gyro error ω̃β; the ahrs docs' value);
  madgwick-0.12: β = 0.12, the value behind the shared README's anchor. NWU earth frame.
- mahony: ahrs.filters.Mahony, its defaults k_P = 1.0, k_I = 0.3 (ENU earth frame).
- ekf: ahrs.filters.EKF, frame ENU, its default noise variances (gyr 0.3², acc 0.5²,
  mag 0.8²), magnetic reference = the dip angle of the first sample (its default would be
  Munich's field); fed the negated accelerometer, which its gravity model expects.
- husp-paper / husp: our dual EKF (firmware/fusion/, variants PAPER and IMPROVED) with
  husp.fusion's defaults of each variant (the improved variant's own in
  husp_improved_default_params), configured for BROAD's sensor (husp_params: its ranges, the
  reference field learnt over the first second), run in the probe frame FRD/NED
  (husp.accuracy.frames).
"""

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from husp.accuracy import frames
from husp.accuracy.resample import Stream
from husp.rotations import quat_from_euler_zyx

GYRO_RANGE_DPS = 2000.0  # myon aktos-t (BROAD's IMU)


@dataclass(frozen=True)
class FilterRun:
    quat: np.ndarray  # (K, 4) q(IMU -> ENU), one per sample
    seconds: float  # the filter's own run time over the whole stream


@dataclass(frozen=True)
class Filter:
    name: str
    params: str  # one line for the report
    run: Callable[[Stream], FilterRun]


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _initial_quat(stream: Stream) -> np.ndarray:
    return frames.quat_from_acc_mag_enu(stream.acc[0], stream.mag[0])


def _dip_deg(stream: Stream) -> float:
    """Dip (inclination) of the first sample's field below the horizontal, degrees."""
    up = stream.acc[0] / np.linalg.norm(stream.acc[0])
    m = stream.mag[0] / np.linalg.norm(stream.mag[0])
    return float(np.degrees(np.arcsin(np.clip(-np.dot(m, up), -1.0, 1.0))))


# --- ours ---------------------------------------------------------------------------------


def husp_params(variant: str, rate: float, **overrides):
    """Our filter configured for BROAD's sensor: its ranges (myon aktos-t: ±2000 °/s, ±16 g)
    and the reference field learnt over the first second (the paper's "short rest" at
    start-up; every BROAD trial starts with > 25 s at rest). Everything else: the defaults."""
    from husp import fusion

    deg = np.pi / 180.0
    return fusion.FusionParams(
        variant=variant,
        gyro_range=0.99 * GYRO_RANGE_DPS * deg,
        acc_range=0.99 * 16 * 9.80665,
        mag_range=0.99 * 1200.0,
        learn_ref_samples=max(1, int(round(rate))),
        **overrides,
    )


def _run_husp(variant: str) -> Callable[[Stream], FilterRun]:
    def run(stream: Stream) -> FilterRun:
        from husp import fusion  # the C core's binding; loaded only when ours run

        params = husp_params(variant, stream.rate)
        gyr = np.ascontiguousarray(frames.imu_to_probe(stream.gyr), dtype=np.float32)
        acc = np.ascontiguousarray(frames.imu_to_probe(stream.acc), dtype=np.float32)
        mag = np.ascontiguousarray(frames.imu_to_probe(stream.mag), dtype=np.float32)
        result, seconds = _timed(lambda: fusion.run_recording(gyr, acc, mag, stream.dt, params))
        seconds = float(getattr(result, "seconds", seconds))  # the C loop's own time if given
        q_b_ned = quat_from_euler_zyx(np.asarray(result.euler, dtype=float))
        return FilterRun(frames.probe_quat_to_broad(q_b_ned), seconds)

    return run


# --- peers --------------------------------------------------------------------------------


def vqf_runner(**params) -> Callable[[Stream], FilterRun]:
    """VQF with its defaults, or with VQF's own keyword parameters (tauAcc=..., tauMag=...)."""

    def run(stream: Stream) -> FilterRun:
        from vqf import VQF

        gyr, acc, mag = (
            np.ascontiguousarray(x, dtype=float) for x in (stream.gyr, stream.acc, stream.mag)
        )
        out, seconds = _timed(lambda: VQF(stream.dt, **params).updateBatch(gyr, acc, mag))
        return FilterRun(np.asarray(out["quat9D"]), seconds)

    return run


def fusion_runner(gain: float = 0.5) -> Callable[[Stream], FilterRun]:
    """x-io Fusion with its README's settings; gain 0.5 by default."""
    return lambda stream: _run_fusion(stream, gain)


def _run_fusion(stream: Stream, gain: float) -> FilterRun:
    import imufusion

    rate = stream.rate
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(
        imufusion.AhrsSettings(
            sample_rate=rate,
            convention=imufusion.CONVENTION_NWU,
            gain=gain,
            gyroscope_range=GYRO_RANGE_DPS,
            acceleration_rejection=10.0,
            magnetic_rejection=10.0,
            rejection_timeout=5.0,  # s: the README's 5 s recovery trigger period
        )
    )
    ahrs.set_sample_period(stream.dt)
    ahrs.set_quaternion(frames.from_enu(_initial_quat(stream)[None], "NWU")[0])
    bias = imufusion.Bias()
    bias.set_settings(imufusion.BiasSettings(sample_rate=rate))
    gyr_dps = np.degrees(stream.gyr)
    acc_g = stream.acc / 9.80665
    mag = np.ascontiguousarray(stream.mag, dtype=float)
    q = np.empty((len(stream), 4))

    def loop():
        for k in range(len(stream)):
            ahrs.update(bias.update(gyr_dps[k]), acc_g[k], mag[k])
            q[k] = ahrs.get_quaternion()

    _, seconds = _timed(loop)
    return FilterRun(frames.to_enu(q, "NWU"), seconds)


def ahrs_runner(kind: str, **kwargs) -> Callable[[Stream], FilterRun]:
    """ahrs' Madgwick, Mahony or EKF ('madgwick', 'mahony', 'ekf') with keyword parameters."""
    return _run_ahrs(kind, **kwargs)


def _run_ahrs(kind: str, **kwargs) -> Callable[[Stream], FilterRun]:
    def run(stream: Stream) -> FilterRun:
        import warnings

        from ahrs import filters

        gyr, acc, mag = (np.array(x, dtype=float) for x in (stream.gyr, stream.acc, stream.mag))
        q0_enu = _initial_quat(stream)
        if kind == "madgwick":
            frame = "NWU"
            make = lambda: filters.Madgwick(  # noqa: E731
                gyr=gyr, acc=acc, mag=mag, frequency=stream.rate,
                q0=frames.from_enu(q0_enu[None], frame)[0], **kwargs,
            )  # fmt: skip
        elif kind == "mahony":
            frame = "ENU"
            make = lambda: filters.Mahony(  # noqa: E731
                gyr=gyr, acc=acc, mag=mag, frequency=stream.rate, q0=q0_enu, **kwargs
            )
        elif kind == "ekf":
            frame = "ENU"
            # its measurement model predicts the gravity direction (a_ref = [0, 0, -1] in ENU),
            # not the accelerometer's specific force: it takes -acc (with +acc its tilt runs
            # away on a static, tilted sensor: tests/test_accuracy_frames.py)
            make = lambda: filters.EKF(  # noqa: E731
                gyr=gyr, acc=-acc, mag=mag, frequency=stream.rate, frame="ENU", q0=q0_enu,
                magnetic_ref=_dip_deg(stream), **kwargs,
            )  # fmt: skip
        else:
            raise ValueError(kind)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            f, seconds = _timed(make)
        return FilterRun(frames.to_enu(np.asarray(f.Q, dtype=float), frame), seconds)

    return run


FILTERS: dict[str, Filter] = {
    f.name: f
    for f in (
        Filter("husp-paper", "dual EKF, paper variant, defaults", _run_husp("paper")),
        Filter("husp", "dual EKF, improved variant, defaults", _run_husp("improved")),
        Filter("vqf", "VQF 9D, default parameters", vqf_runner()),
        Filter(
            "fusion",
            "imufusion: gain 0.5, gyro range 2000 °/s, acc/mag rejection 10°, "
            "recovery 5 s, gyro bias algorithm",
            fusion_runner(),
        ),
        Filter("madgwick", "ahrs Madgwick MARG, β = 0.041 (ahrs default)", _run_ahrs("madgwick")),
        Filter(
            "madgwick-0.12",
            "ahrs Madgwick MARG, β = 0.12 (the anchor's)",
            _run_ahrs("madgwick", gain=0.12),
        ),
        Filter("mahony", "ahrs Mahony, k_P = 1.0, k_I = 0.3 (defaults)", _run_ahrs("mahony")),
        Filter(
            "ekf",
            "ahrs EKF, ENU, noises gyr 0.3², acc 0.5², mag 0.8² (defaults), "
            "magnetic_ref = first sample's dip",
            _run_ahrs("ekf"),
        ),
    )
}

#: Peers that run in pure Python (ahrs): slow at the native rate.
PURE_PYTHON = ("madgwick", "madgwick-0.12", "mahony", "ekf")


def get_filters(names: list[str] | None) -> list[Filter]:
    if not names:
        return list(FILTERS.values())
    unknown = [n for n in names if n not in FILTERS]
    if unknown:
        raise ValueError(f"unknown filter(s) {', '.join(unknown)}; have {', '.join(FILTERS)}")
    return [FILTERS[n] for n in names]
