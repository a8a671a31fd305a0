"""`husp bench frame_decode`: what a frame with its contours costs to encode on the server
and to decode in the page (docs/app.md "Timing").

The bundled case's image at its first target with every structure's outline, encoded as the
server sends it (husp/server/frames.py encode_frame, timed in Python) and decoded as the page
does (web/src/net/socket.ts decodeFrame, transpiled as the page runs it and timed in Node,
bench/frame_decode.mjs). With `--baseline CHECKOUT` the other checkout's encoder and decoder
on its own frame, in the same run. Printed per checkout: the message's size and its JSON's,
the encode's and the decode's median, and the outlines' points the page got.

    husp bench frame_decode [--case femoral-triangle-sax] [--runs 60] [--baseline CHECKOUT]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CASE = "femoral-triangle-sax"

# run with the checkout's husp first on the path: its frame, its encoder's median time
ENCODE = """
import json, statistics, struct, sys, time
from pathlib import Path
from husp.server import shapes
from husp.server.frames import encode_frame
from husp.server.library import CaseLibrary
from husp.server.pose import Pose
cases, case_id, out, runs = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3]), int(sys.argv[4])
lib = CaseLibrary(cases)
live = lib.get(case_id if case_id in lib.ids() else lib.ids()[0])
t = live.case.targets[0].pose if live.case.targets else Pose()
pose = Pose(x_mm=t.x_mm, y_mm=t.y_mm, roll_deg=t.roll_deg, pitch_deg=t.pitch_deg,
            yaw_deg=t.yaw_deg)
image, header = live.frame(pose, contours=True)
meta = shapes.frame(header, live.id, pose, 0)
times = []
for _ in range(runs):
    t0 = time.perf_counter()
    data = encode_frame(meta, image, "raw")
    times.append((time.perf_counter() - t0) * 1e3)
out.write_bytes(data)
(n,) = struct.unpack_from("<I", data, 4)
print(json.dumps({"encode_ms": statistics.median(times), "bytes": len(data), "json": n,
                  "case": live.id}))
"""


def measure(checkout: Path, cases: Path, case_id: str, runs: int, tmp: Path) -> dict:
    frame = tmp / f"frame-{abs(hash(checkout))}.bin"
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    enc = subprocess.run([sys.executable, "-c", ENCODE, str(cases), case_id, str(frame),
                          str(runs)], cwd=tmp, env=env, capture_output=True, text=True,
                         check=True)  # fmt: skip
    got = json.loads(enc.stdout.strip().splitlines()[-1])
    dec = subprocess.run(["node", str(REPO / "bench" / "frame_decode.mjs"),
                          str(checkout / "web" / "src" / "net" / "socket.ts"), str(frame),
                          str(runs)], capture_output=True, text=True, check=True)  # fmt: skip
    d = json.loads(dec.stdout)
    return {**got, **d, "decode_ms": statistics.median(d["times"][1:])}


def main() -> int:
    ap = argparse.ArgumentParser(prog="husp bench frame_decode", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--cases", type=Path, default=REPO / "cache" / "cases", help="case library")
    ap.add_argument("--case", default=DEFAULT_CASE, help="case id")
    ap.add_argument("--runs", type=int, default=60, help="encodes and decodes timed")
    ap.add_argument(
        "--baseline",
        type=Path,
        default=None,
        metavar="CHECKOUT",
        help="also another checkout's encoder and decoder (its husp/ and web/src/)",
    )
    args = ap.parse_args()
    if args.runs < 2:
        ap.error("--runs: at least 2")
    checkouts = [("this", REPO)]
    if args.baseline is not None:
        base = args.baseline.resolve()
        if (
            not (base / "husp" / "server" / "frames.py").is_file()
            or not (base / "web" / "src" / "net" / "socket.ts").is_file()
        ):
            print(f"husp bench frame_decode: --baseline {base}: not a HUSP checkout "
                  "(husp/server/frames.py, web/src/net/socket.ts)", file=sys.stderr)  # fmt: skip
            return 2
        checkouts.insert(0, ("baseline", base))
    print("HUSP frame with every outline: server encode (Python) and page decode (Node)")
    print(f"{'checkout':>9} {'kB':>7} {'JSON kB':>8} {'encode ms':>10} {'decode ms':>10} "
          f"{'contours':>9} {'points':>7}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for name, checkout in checkouts:
            r = measure(checkout, args.cases.resolve(), args.case, args.runs, Path(tmp))
            print(f"{name:>9} {r['bytes'] / 1e3:7.1f} {r['json'] / 1e3:8.1f} "
                  f"{r['encode_ms']:10.2f} {r['decode_ms']:10.2f} {r['contours']:9d} "
                  f"{r['points']:7d}  ({r['case']}, {r['pixels']} pixels; load "
                  f"{os.getloadavg()[0]:.1f})", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
