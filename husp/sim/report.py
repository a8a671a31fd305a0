"""`husp rig-report`: the servo-rig figures (the paper's four panels per test) and
DIR/report.md with the measured figures and the acceptance criteria of issue 2."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # the OO API: no pyplot, no GUI backend
from tqdm import tqdm

from husp.rotations import wrap_rad
from husp.sim.rig import (
    ANGLES,
    BIAS_DPS,
    BiasResult,
    RigResult,
    run_bias_experiment,
    run_rig_test,
    run_scenario,
)

#: Acceptance criteria (issue 2).
MAX_HOLD_ERROR_DEG = 1.0
MIN_NOISE_RATIO = 5.0
MAX_BIAS_ERROR_DPS = 0.05
MAX_BIAS_YAW_ERROR_DEG = 1.0
AXES = ("x", "y", "z")


def plot_rig(r: RigResult, path: Path) -> None:
    s = r.samples
    fig = Figure(figsize=(9, 10))
    ax = fig.subplots(4, 1, sharex=True)
    for i, c in enumerate(AXES):
        ax[0].plot(s.t, s.acc[:, i], lw=0.8, label=c)
        ax[1].plot(s.t, np.degrees(s.gyr[:, i]), lw=0.8, label=c)
        ax[2].plot(s.t, s.mag[:, i], lw=0.8, label=c)
    ax[0].set_ylabel("accelerometer (m/s²)")
    ax[1].set_ylabel("gyroscope (°/s)")
    ax[2].set_ylabel("magnetometer (µT)")
    for i, name in enumerate(ANGLES):
        (ln,) = ax[3].plot(s.t, np.degrees(r.euler[:, i]), lw=1.2, label=f"{name} estimated")
        ax[3].plot(s.t, np.degrees(s.truth.euler[:, i]), "--", color=ln.get_color(), lw=1.0,
                   label=f"{name} true")  # fmt: skip
    ax[3].set_ylabel("angle (°)")
    ax[3].set_xlabel("time (s)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=7, ncol=3)
    fig.suptitle(
        f"{r.name}: simulated MPU-9150 at {s.rate_hz:g} Hz, dual EKF (C core); "
        f"max hold error {r.max_hold_error_deg.max():.2f}°"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_bias(b: BiasResult, path: Path) -> None:
    s = b.samples
    fig = Figure(figsize=(9, 6))
    ax = fig.subplots(2, 1, sharex=True)
    ax[0].plot(s.t, np.degrees(b.bias), label="estimated yaw-rate bias")
    ax[0].plot(s.t, np.degrees(b.true_bias), "--", label="true gyro z bias")
    ax[0].axvline(b.t_eval, color="grey", lw=0.8)
    ax[0].set_ylabel("bias (°/s)")
    err = np.degrees(wrap_rad(b.euler[:, 2] - s.truth.euler[:, 2]))
    ax[1].plot(s.t, err, lw=0.8, label="yaw error")
    ax[1].axhline(1.0, color="r", lw=0.6)
    ax[1].axhline(-1.0, color="r", lw=0.6)
    ax[1].set_ylabel("yaw error (°)")
    ax[1].set_xlabel("time (s)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    fig.suptitle(
        f"Yaw gyro bias {BIAS_DPS:g} °/s: error {b.bias_error_dps:.3f} °/s at "
        f"{b.t_eval:g} s, max |yaw error| {b.max_yaw_error_deg:.2f}°"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _f(x, fmt="{:.3f}") -> str:
    return "–" if x is None or (isinstance(x, float) and np.isnan(x)) else fmt.format(x)


def rig_table(r: RigResult) -> list[str]:
    period = 1.0 / r.samples.rate_hz
    lines = [
        "| angle | RMSE (°) | max \\|hold error\\| (°) | estimate noise (°) "
        "| accel/mag noise (°) | ratio | lag vs stamp (ms) | lag vs read time (ms) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, name in enumerate(ANGLES):
        lag = r.lag_s[i]
        lines.append(
            f"| {name} | {r.rmse_deg[i]:.3f} | {r.max_hold_error_deg[i]:.3f} | "
            f"{r.est_noise_deg[i]:.4f} | {r.raw_noise_deg[i]:.4f} | {r.noise_ratio[i]:.1f} | "
            f"{_f(lag * 1000, '{:+.1f}')} | {_f((lag + period / 2) * 1000, '{:+.1f}')} |"
        )
    lines += [
        "",
        f"Sample period {period * 1000:.1f} ms. Steady-state error per hold "
        f"(mean over the hold after {2.0:g} s settling, °):",
        "",
        "| hold | t (s) | target (°) | roll | pitch | yaw |",
        "|---|---|---|---|---|---|",
    ]
    for k, h in enumerate(r.holds):
        tgt = h.target_deg[r.axis]
        e = h.error_deg
        lines.append(
            f"| {k + 1} | {h.t_start:.1f}–{h.t_end:.1f} | {ANGLES[r.axis]} {tgt:.0f} | "
            f"{e[0]:+.3f} | {e[1]:+.3f} | {e[2]:+.3f} |"
        )
    return lines


def criteria(results: list[RigResult], bias: BiasResult) -> list[tuple[str, str, bool]]:
    rows = []
    for r in results:
        period = 1.0 / r.samples.rate_hz
        he = r.max_hold_error_deg.max()
        rows.append((f"{r.name}: steady-state error in every hold < 1° (all angles)",
                     f"max {he:.3f}°", he < MAX_HOLD_ERROR_DEG))  # fmt: skip
        nr = r.noise_ratio.min()
        rows.append((f"{r.name}: estimate noise ≥ 5× lower than accel/mag angles",
                     f"min ratio {nr:.1f}×", nr >= MIN_NOISE_RATIO))  # fmt: skip
        lag = abs(r.lag_s[r.axis])
        rows.append((f"{r.name}: lag < one sample period ({period * 1000:.1f} ms)",
                     f"{r.lag_s[r.axis] * 1000:+.1f} ms", lag < period))  # fmt: skip
    rows.append((f"bias {BIAS_DPS:g} °/s estimated within 0.05 °/s after {bias.t_eval:g} s",
                 f"error {bias.bias_error_dps:.4f} °/s",
                 bias.bias_error_dps < MAX_BIAS_ERROR_DPS))  # fmt: skip
    rows.append(("bias experiment: yaw held within 1°",
                 f"max {bias.max_yaw_error_deg:.3f}°",
                 bias.max_yaw_error_deg < MAX_BIAS_YAW_ERROR_DEG))  # fmt: skip
    return rows


def _params_text(p) -> str:
    try:
        d = asdict(p)
    except TypeError:
        d = {k: v for k, v in vars(p).items() if not k.startswith("_")}
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in d.items())


SEED_HEADER = [
    "| seed | max hold error (°) | min noise ratio | max \\|lag\\| (ms) "
    "| bias error (°/s) | max yaw error, bias run (°) |",
    "|---|---|---|---|---|---|",
]


def _seed_row(sd: int, rs: list[RigResult], b: BiasResult) -> str:
    he = max(r.max_hold_error_deg.max() for r in rs)
    nr = min(r.noise_ratio.min() for r in rs)
    lag = max(abs(r.lag_s[r.axis]) for r in rs) * 1000
    return (f"| {sd} | {he:.3f} | {nr:.1f} | {lag:.1f} | {b.bias_error_dps:.4f} | "
            f"{b.max_yaw_error_deg:.3f} |")  # fmt: skip


def _seed_summary(rate_hz: float, seeds, bar) -> list[str]:
    """Worst cases of each criterion for further seeds (how robust the figures are)."""
    lines = []
    for sd in seeds:
        rs = []
        for n in (1, 2, 3):
            rs.append(run_rig_test(n, seed=sd, rate_hz=rate_hz))
            bar.update(1)
        b = run_bias_experiment(seed=sd, rate_hz=rate_hz)
        bar.update(1)
        lines.append(_seed_row(sd, rs, b))
    return lines


def write_rig_report(out_dir: Path, seed: int = 1, rate_hz: float = 30.0,
                     progress: bool = True, extra_seeds: int = 4) -> Path:  # fmt: skip
    """Run the three servo tests and the bias experiment (seed `seed`, with figures), and
    the same for `extra_seeds` further seeds (worst cases only); write the PNGs and
    DIR/report.md. Returns the report's path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    seeds = [seed + 1 + i for i in range(extra_seeds)]
    scenarios = ("scan", "tremor", "tapping", "magnet", "table")
    bar = tqdm(total=4 * (1 + len(seeds)) + 3 + len(scenarios), desc="rig tests", unit="run",
               disable=not progress)  # fmt: skip
    results = []
    for n in (1, 2, 3):
        bar.set_postfix_str(f"test {n}, seed {seed}")
        r = run_rig_test(n, seed=seed, rate_hz=rate_hz)
        plot_rig(r, out_dir / f"{r.name}.png")
        results.append(r)
        bar.update(1)
    bar.set_postfix_str(f"bias, seed {seed}")
    bias = run_bias_experiment(seed=seed, rate_hz=rate_hz)
    plot_bias(bias, out_dir / "bias.png")
    bar.update(1)
    bar.set_postfix_str(f"seeds {seeds[0]}–{seeds[-1]}" if seeds else "")
    summary = _seed_summary(rate_hz, seeds, bar) if seeds else []
    bar.set_postfix_str("filter defaults")
    defaults = []
    for n in (1, 2, 3):
        defaults.append(run_rig_test(n, seed=seed, rate_hz=rate_hz, params_mode="defaults"))
        bar.update(1)
    bar.set_postfix_str("disturbance scenarios")
    scen = []
    for name in scenarios:
        scen.append(run_scenario(name, seed=seed, rate_hz=rate_hz))
        bar.update(1)
    bar.close()
    cfg = results[0].samples.config
    rows = criteria(results, bias)
    period_ms = 1000.0 / rate_hz
    md = [
        "# Servo-rig report (paper §3.1, figs. 5–7), simulated",
        "",
        f"`husp rig-report --out {out_dir} --seed {seed} --rate {rate_hz:g}`. The MPU-9150 "
        f"model (husp/sim, docs/simulator.md) at {rate_hz:g} Hz: DLPF_CFG {cfg.dlpf_cfg}, "
        f"±{cfg.gyro_fs_dps} °/s, ±{cfg.accel_fs_g} g, gyro "
        f"{np.degrees(cfg.gyro_noise_density):.3g} °/s/√Hz, accel "
        f"{cfg.accel_noise_density / 9.80665 * 1e6:.0f} µg/√Hz, mag {cfg.mag_noise_ut:g} µT "
        f"rms, residual biases (gyro σ {np.degrees(cfg.gyro_bias_std):g} °/s, accel σ "
        f"{cfg.accel_bias_std:g} m/s²) and drift; each sample averages gyro/accel over its "
        f"interval and is stamped at its middle; read jitter {cfg.jitter_std_s * 1000:g} ms. "
        "Filter: the C dual EKF (husp.fusion.run_recording), noise variances from the first "
        "10 s hold (the paper's rest-variance method, husp_fusion_noise_from_rest), reference "
        "field learnt over the first second of that rest, gravity of the site.",
        "",
        f"Filter parameters (test 1): {_params_text(results[0].params)}",
        "",
        "## Acceptance criteria (issue 2)",
        "",
        "| criterion | measured | pass |",
        "|---|---|---|",
        *[f"| {c} | {m} | {'yes' if ok else '**NO**'} |" for c, m, ok in rows],
        "",
        "Definitions: hold error = mean of estimate − truth over each hold after 2 s of "
        "settling; noise = standard deviation in the settled holds about a quadratic trend "
        "(so slow convergence is not counted as noise), RMS over the holds, for the estimate "
        "and for the angles straight from accelerometer + magnetometer (tilt-compensated "
        "compass); lag = the shift τ minimising Σ(estimate(t) − truth(t − τ))² around the "
        "moves, truth evaluated continuously, t = the sample stamps (interval middles); "
        "positive = the estimate lags.",
        "",
        f"On the lag: the filter's output after sample k has integrated the interval's mean "
        f"rate over the whole interval, so it is the attitude at the END of the interval (the "
        f"read time), half a period ({period_ms / 2:.1f} ms) after the sample's mid-interval "
        f"stamp, less the sensor's DLPF delay ({cfg.dlpf()[3] * 1000:g} ms gyro). Against "
        f"the stamps it therefore LEADS by about {period_ms / 2 - cfg.dlpf()[3] * 1000:.1f} "
        f"ms (negative lag below); against the read times the lag is the figure below + "
        f"{period_ms / 2:.1f} ms, i.e. about the DLPF delay. Either way well under one "
        f"sample period: the filter adds no delay of its own.",
        "",
    ]
    if summary:
        md += ["### Robustness: worst case over the three tests, per seed", "", *SEED_HEADER,
               _seed_row(seed, results, bias), *summary, ""]  # fmt: skip
    md += [
        "### The filter's documented defaults",
        "",
        "The same tests with `FusionParams()` as they come from husp_fusion_default_params "
        "(no rest-variance step, configured WMM reference field, g = 9.80665):",
        "",
        "| test | max hold error (°) | min noise ratio | lag (ms) |",
        "|---|---|---|---|",
        *[f"| {r.name} | {r.max_hold_error_deg.max():.3f} | {r.noise_ratio.min():.1f} | "
          f"{r.lag_s[r.axis] * 1000:+.1f} |" for r in defaults],
        "",
    ]  # fmt: skip
    for r in results:
        md += [f"## {r.name}", "", f"![{r.name}]({r.name}.png)", "", *rig_table(r), ""]
    k = int(np.searchsorted(bias.samples.t, bias.t_eval))
    md += [
        "## Yaw gyro bias",
        "",
        "![bias](bias.png)",
        "",
        f"Level probe at yaw 30°, gyro z bias {BIAS_DPS:g} °/s (plus the model's residual "
        f"biases and drift on all axes), the filter started with bias 0 and the site's "
        f"configured reference field. Estimated bias at {bias.t_eval:g} s: "
        f"{np.degrees(bias.bias[k]):.4f} °/s (true {np.degrees(bias.true_bias[k]):.4f} °/s), "
        f"error {bias.bias_error_dps:.4f} °/s; max |yaw error| over 1–{bias.t_eval:g} s: "
        f"{bias.max_yaw_error_deg:.3f}°.",
        "",
    ]
    md += [
        "## Disturbance scenarios (information; no criterion)",
        "",
        "Named scenarios of `husp sim export` through the same filter (rest-variance "
        "parameters from their first 2 s): the largest error after the start, estimate vs "
        "the accel/mag angles, and how many samples the filter flagged.",
        "",
        "| scenario | max error roll / pitch / yaw (°) | accel/mag angles (°) "
        "| RMSE (°) | MAG_REJECTED | ACC_REJECTED |",
        "|---|---|---|---|---|---|",
        *[f"| {r.name}: {r.description} | {' / '.join(f'{v:.2f}' for v in r.max_error_deg)} "
          f"| {' / '.join(f'{v:.2f}' for v in r.max_raw_error_deg)} "
          f"| {' / '.join(f'{v:.2f}' for v in r.rmse_deg)} | {r.mag_rejected} "
          f"| {r.acc_rejected} |" for r in scen],
        "",
    ]  # fmt: skip
    path = out_dir / "report.md"
    path.write_text("\n".join(md), encoding="utf-8")
    return path
