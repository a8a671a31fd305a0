"""Ablation of the improved variant's steps on BROAD (BROAD's metric, averages per group):
each step switched off from the default set and each optional step switched on.

    husp bench accuracy_ablation [--data DIR] [--rate 30] [--out FILE.md]
"""

import argparse
import dataclasses
import sys

import numpy as np
from tqdm import tqdm

from husp import fusion
from husp.accuracy import frames, peers, trial_group
from husp.accuracy.bench_support import add_trial_args, emit_table, load_streams
from husp.accuracy.metrics import error_angles, rmse
from husp.rotations import quat_from_euler_zyx


def score(streams, **overrides) -> dict[str, tuple[float, float, float]]:
    """(heading, inclination, total) RMSE averaged per group."""
    per = {}
    for s in streams:
        p = peers.husp_params("improved", s.rate)
        p = dataclasses.replace(p, improved=p.improved | overrides)
        euler = fusion.run_recording(
            frames.imu_to_probe(s.gyr), frames.imu_to_probe(s.acc), frames.imu_to_probe(s.mag),
            s.dt, p,
        ).euler  # fmt: skip
        q = frames.probe_quat_to_broad(quat_from_euler_zyx(euler))
        r = rmse(error_angles(q, s.ref), s.movement)
        per.setdefault(trial_group(s.trial), []).append(
            (r.heading_deg, r.inclination_deg, r.total_deg)
        )
    return {g: tuple(np.mean(v, axis=0)) for g, v in per.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="husp bench accuracy_ablation", description=__doc__.split("\n")[0]
    )
    add_trial_args(ap)
    args = ap.parse_args(argv)
    streams = load_streams(ap, args)
    default = fusion.c_defaults("improved")["improved"]["features"]
    FEATURES = fusion.IMPROVED_FEATURES
    rows = [("paper steps only (features = 0)", 0), ("default", default)]
    for name, bit in FEATURES.items():
        if name == "exact":
            # without it the paper's steps run (on bias3/midstamp inputs); the others need it
            rows.append(("default − exact (paper steps + bias3, midstamp)", default & ~bit))
        elif default & bit:
            rows.append((f"default − {name}", default & ~bit))
        else:
            rows.append((f"default + {name}", default | bit))
    rows.append(("all steps", sum(FEATURES.values())))
    # the default built up one step at a time, in the order of docs/accuracy.md
    cum = 0
    for name in ("exact", "midstamp", "bias3", "acc_lpf", "gyro_err", "mag_heading", "mag_gate"):
        if default & FEATURES[name]:
            cum |= FEATURES[name]
            rows.append((f"cumulative: … + {name}", cum))
    lines = [
        f"Ablation at {args.rate} Hz, BROAD ({len(streams)} trials), RMSE averages in degrees",
        "",
        "| variant | features | undisturbed total | heading | incl. "
        "| disturbed total | heading | incl. |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, feat in tqdm(rows, desc="ablation"):
        m = score(streams, features=feat)
        u, d = m.get("undisturbed", (np.nan,) * 3), m.get("disturbed", (np.nan,) * 3)
        lines.append(
            f"| {label} | {feat} | **{u[2]:.2f}** | {u[0]:.2f} | {u[1]:.2f} "
            f"| **{d[2]:.2f}** | {d[0]:.2f} | {d[1]:.2f} |"
        )
    emit_table(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
