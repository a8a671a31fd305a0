"""`husp bench server_wait`: where the server's share of a frame's latency (the latency
benchmark's "source -> sent", docs/app.md "Timing") goes: does the frame wait on anything
it need not?

The real server (`husp serve --probe virtual`, the firmware's virtual probe at each rate)
runs with its steps timed from outside (wrappers set before it starts; nothing in the server
changes): for each new pose, from its stamp (its bytes read from the serial line) to the
start of its render (the wait: the frame before still in flight until the page's `ack`, the
render before it, the loop's turn), the render (husp.server.library.LiveCase.frame_parts:
image, target check, header), the encode (husp.server.frames.encode_frame and the JSON),
and the way back to the loop and into the socket (send_bytes). Headless Chromium shows the
case, image only, the server's pixels (?3d=off&gpu=off), as `husp bench latency` opens it.
Printed per rate: median / p99 of each step in ms, and the share of the poses that found
the frame before still unacknowledged.

    husp bench server_wait [--rates 30 100] [--seconds 10] [--case femoral-triangle-sax]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
from latency import CHROMIUM, CHROMIUM_ARGS, free_port, get_json, stop, wait_for  # noqa: E402

# Run in the server's process before `husp serve`: each step's moment per pose seq, dumped
# to $HUSP_WAIT_OUT when the server stops.
PATCH = r"""
import atexit, json, os, sys, time
from aiohttp import web
from husp.server import hub as hubmod, library, page as pagemod

steps = {}  # seq -> {src, start, rendered, encoded, sent, in_flight}
acks = []

orig_parts = library.LiveCase.frame_parts
def frame_parts(self, pose, *a, **k):
    t0 = time.monotonic_ns()
    out = orig_parts(self, pose, *a, **k)
    if pose.seq not in steps:  # a still probe's beat renders the same pose again
        steps[pose.seq] = {"src": pose.t_src_ns, "start": t0, "rendered": time.monotonic_ns()}
    return out
library.LiveCase.frame_parts = frame_parts

orig_encode = hubmod.encode_frame
def encode_frame(meta, *a, **k):
    out = orig_encode(meta, *a, **k)
    s = steps.get(meta["seq"])
    if s is not None and "encoded" not in s:
        s["encoded"] = time.monotonic_ns()
    return out
hubmod.encode_frame = encode_frame

orig_send = web.WebSocketResponse.send_bytes
async def send_bytes(self, data, *a, **k):
    t = time.monotonic_ns()
    n = int.from_bytes(data[4:8], "little")
    s = steps.get(json.loads(data[8 : 8 + n])["seq"])
    if s is not None and "sent" not in s:
        s["sent"] = t
    return await orig_send(self, data, *a, **k)
web.WebSocketResponse.send_bytes = send_bytes

orig_ack = pagemod.Page.on_ack
async def on_ack(self, msg):
    acks.append(time.monotonic_ns())
    return await orig_ack(self, msg)
pagemod.Page.on_ack = on_ack
pagemod.HANDLERS["ack"] = on_ack

def dump():
    with open(os.environ["HUSP_WAIT_OUT"], "w") as f:
        json.dump({"steps": steps, "acks": acks}, f)
atexit.register(dump)

from husp.cli import main
sys.exit(main(sys.argv[1:]))
"""


def measure(rate: float, seconds: float, cases: Path, case_id: str) -> dict:
    port = free_port()
    out = Path(tempfile.mkstemp(prefix="husp-wait-", suffix=".json")[1])
    env = {**os.environ, "HUSP_WAIT_OUT": str(out), "PYTHONPATH": str(REPO)}
    server = subprocess.Popen(
        [sys.executable, "-c", PATCH, "serve", "--probe", "virtual", "--rate", str(rate),
         "--port", str(port), "--cases", str(cases)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env,
    )  # fmt: skip
    base = f"http://127.0.0.1:{port}"
    profile = tempfile.mkdtemp(prefix="husp-bench-chromium-")
    browser = None
    try:
        wait_for(lambda: get_json(base + "/api/status")["source"]["state"] == "connected", 30,
                 "the virtual probe")  # fmt: skip
        url = f"{base}/?3d=off&gpu=off#case={case_id}"
        browser = subprocess.Popen(
            [CHROMIUM, *CHROMIUM_ARGS, f"--user-data-dir={profile}", url],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        wait_for(lambda: get_json(base + "/api/latency")["source_to_sent"]["count"] > 20, 120,
                 "the page to draw images")  # fmt: skip
        time.sleep(2.0)
        t0 = time.monotonic_ns()
        time.sleep(seconds)
        t1 = time.monotonic_ns()
    finally:
        stop(browser, server, profile, server_wait_s=15.0)
    got = json.loads(out.read_text() or "{}")
    out.unlink(missing_ok=True)
    rows = [s for s in got.get("steps", {}).values()
            if {"sent", "encoded"} <= s.keys() and t0 <= s["src"] <= t1]  # fmt: skip
    acks = np.array(sorted(got.get("acks", [])))
    return {"rows": rows, "acks": acks}


def _ms(rows: list[dict], a: str, b: str) -> np.ndarray:
    """Each pose's time (ms) from step a to step b."""
    return np.array([(s[b] - s[a]) / 1e6 for s in rows])


def _cell(v: np.ndarray) -> str:
    return f"{np.median(v):6.2f} / {np.percentile(v, 99):6.2f}" if len(v) else f"{'-':>15}"


def main() -> int:
    ap = argparse.ArgumentParser(prog="husp bench server_wait", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--rates", type=float, nargs="+", default=[30.0, 100.0])
    ap.add_argument("--seconds", type=float, default=10.0, help="measuring time per rate")
    ap.add_argument("--cases", type=Path, default=REPO / "cache" / "cases", help="case library")
    ap.add_argument("--case", default="femoral-triangle-sax", help="case id")
    args = ap.parse_args()
    print("HUSP server's share of a frame, step by step (median / p99 in ms; image only, "
          "the server's pixels)")  # fmt: skip
    print(f"{'rate':>7} {'frames':>6}  {'pose -> render':>15}  {'render':>15}  {'encode':>15}  "
          f"{'-> socket':>15}  {'pose -> sent':>15}  waited on ack")  # fmt: skip
    for rate in args.rates:
        r = measure(rate, args.seconds, args.cases, args.case)
        rows, acks = r["rows"], r["acks"]
        if not rows:
            print(f"{rate:5.0f}Hz  (no frame timed)")
            continue

        # a pose waited on the ack when the page's ack came between its stamp and its render
        waited = sum(1 for s in rows if len(acks) and np.any((acks > s["src"]) &
                                                             (acks <= s["start"])))  # fmt: skip
        cells = "  ".join(_cell(_ms(rows, a, b)) for a, b in (
            ("src", "start"), ("start", "rendered"), ("rendered", "encoded"), ("encoded", "sent"),
            ("src", "sent"),
        ))  # fmt: skip
        print(f"{rate:5.0f}Hz {len(rows):6d}  {cells}  {100.0 * waited / len(rows):5.1f}%  "
              f"(load {os.getloadavg()[0]:.1f})", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
