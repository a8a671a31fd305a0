"""`husp bench capture`: the capture rate and the temporal calibration's lag error.

For each seeded lag, the synthetic scanner (husp.capture.synthetic) renders the bundled
wrist case along a seeded wiggle into an mp4 shown that lag late; `husp capture` records it
live with the poses replayed from a HUSP recording, as in tests/test_capture_lag.py.
Printed per lag: frames captured and dropped, the capture rate (frames per second of host
time), the lag found against the true one (the seeded lag plus the offset between the two
streams' starts on the host clock), the error, and the correlation and sharpness of the
peak.

    husp bench capture [--lags MS,MS,...] [--seconds S] [--fps F] [--case DIR]
"""

import argparse
import contextlib
import io
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(prog="husp bench capture", description=__doc__.split("\n")[0])
    ap.add_argument("--lags", default="0,85,170,300", help="seeded lags, ms (0,85,170,300)")
    ap.add_argument("--seconds", type=float, default=8.0, help="length of each video (8)")
    ap.add_argument("--fps", type=float, default=30.0, help="video frame rate (30)")
    ap.add_argument("--case", default=str(REPO / "cache" / "cases" / "wrist-carpal-tunnel"))
    args = ap.parse_args()

    from husp.capture.part import read_part
    from husp.capture.synthetic import render_video, wiggle, write_recording
    from husp.cases import load_case
    from husp.cli import main as husp

    if not (Path(args.case) / "case.json").is_file():
        print(f"no case at {args.case}: run `make demo` once (it builds the bundled cases)")
        return 2
    case = load_case(args.case)
    lags = [float(v) for v in args.lags.split(",")]
    print(f"case {case.id}, {args.seconds:g} s videos at {args.fps:g} fps, poses at 100 Hz")
    print(f"{'lag ms':>7} {'frames':>6} {'drop':>4} {'fps':>5} {'found ms':>8} {'true ms':>8} "
          f"{'error ms':>8} {'corr':>5} {'sharp':>5}")  # fmt: skip
    errors = []
    with tempfile.TemporaryDirectory(prefix="husp-bench-capture-") as tmp:
        for seed, lag_ms in enumerate(lags):
            d = Path(tmp) / f"lag{seed}"
            d.mkdir()
            poses = wiggle(args.seconds, seed=seed)
            render_video(case, poses, lag_ms / 1e3, d / "scan.mp4", fps=args.fps)
            write_recording(poses, d / "poses.jsonl")
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                code = husp(["capture", "--video", str(d / "scan.mp4"),
                             "--probe", f"replay:{d / 'poses.jsonl'}", "--out", str(d / "case"),
                             "--depth-mm", f"{case.probe.depth_mm}", "--keep-part"])  # fmt: skip
            part = read_part(d / "case.part")
            true_ms = lag_ms + 1e3 * float(part.stamps_s[0] - part.poses[0].t_host_s)
            span = float(part.stamps_s[-1] - part.stamps_s[0])
            fps = (len(part.stamps_s) - 1) / span if span > 0 else 0.0
            if code != 0:
                last = err.getvalue().strip().splitlines()[-1]
                print(f"{lag_ms:7.0f} {len(part.stamps_s):6d}  capture failed: {last}")
                continue
            prov = load_case(d / "case").provenance
            cal = prov["capture"]["temporal_calibration"]
            e = cal["lag_ms"] - true_ms
            errors.append(abs(e))
            print(f"{lag_ms:7.0f} {len(part.stamps_s):6d} {prov['video_dropped']:4d} {fps:5.1f} "
                  f"{cal['lag_ms']:8.1f} {true_ms:8.1f} {e:8.1f} {cal['correlation']:5.2f} "
                  f"{cal['sharpness']:5.2f}")  # fmt: skip
    if errors:
        print(f"lag error: median {np.median(errors):.1f} ms, max {max(errors):.1f} ms "
              f"(one frame = {1e3 / args.fps:.1f} ms)")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
