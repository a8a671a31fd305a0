"""`husp bench socket_floor`: what a frame's bytes cost on their way from the server's
send to the page's message handler, with nothing else running — the floor under the
latency benchmark's "sent -> received" stage (docs/app.md "Timing").

A bare aiohttp server on loopback sends one message at a time (the next once the page
said it had the last, as the app's flow control does) to the same headless Chromium the
latency benchmark starts (web/tests/chromium.json). The page stamps each message when its
handler runs, in the server's monotonic clock (NTP-style pings over the same socket, the
shortest round trip: as web/src/net/socket.ts), so `received - sent` is the socket's own
cost: the server's write, the loopback, Chromium's network process and the hand-over to the
page's thread. Each row is one way of receiving:

  deflate  permessage-deflate on (aiohttp's default, which Chromium accepts: the server
           compresses each message, Chromium's network process inflates it)
  plain    no compression (the server's WebSocketResponse(compress=False))
  worker   plain, the socket opened in a dedicated Worker: the message lands off the
           page's main thread (its handler then transfers the buffer to the page)

for the bundled case's real frame (the image at its first target, encoded as the server
sends it: `frame`), a 1 kB message (`1 kB`), and for each size given with `--sizes` (kB) the
frame's bytes repeated or cut to that many (e.g. 560: a frame with every outline as JSON).

    husp bench socket_floor [--messages 300] [--period-ms 33] [--case femoral-triangle-sax]
                            [--modes deflate plain worker] [--sizes KB ...]
"""

import argparse
import asyncio
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from aiohttp import WSMsgType, web

REPO = Path(__file__).resolve().parents[1]
_FLAGS = json.loads((REPO / "web" / "tests" / "chromium.json").read_text())
CHROMIUM = os.environ.get("HUSP_CHROMIUM", _FLAGS["executable"])
DEFAULT_CASE = "femoral-triangle-sax"

# The page: one socket (on its main thread, or in a Worker), pings for the clock, and a
# `got` for each binary message with the moment its handler ran, in the server's clock.
RECEIVER_JS = r"""
function receiver(url, post) {
  let offsetNs = 0, bestRtt = Infinity;
  const ws = new WebSocket(url);
  ws.binaryType = "arraybuffer";
  const ping = () => ws.send(JSON.stringify({ type: "ping", t: performance.now() }));
  ws.onopen = () => {
    for (let i = 0; i < 20; i++) setTimeout(ping, i * 25);
    setInterval(ping, 250);
  };
  ws.onmessage = (ev) => {
    const now = performance.now();
    if (typeof ev.data === "string") {
      const m = JSON.parse(ev.data);
      const rtt = now - m.t;
      if (rtt <= bestRtt) { bestRtt = rtt; offsetNs = m.server_ns - ((m.t + now) / 2) * 1e6; }
      return;
    }
    const seq = new DataView(ev.data).getUint32(0, true);
    const got = { type: "got", seq, received_ns: now * 1e6 + offsetNs, rtt: bestRtt };
    // `post` hands the buffer on and answers when it is in the page's hands (a Worker's
    // page: its own clock's moment, on the shared time origin), else at once
    post(ev.data, (pageAbsMs) => {
      if (pageAbsMs !== null) got.page_ns = (pageAbsMs - performance.timeOrigin) * 1e6 + offsetNs;
      ws.send(JSON.stringify(got));
    });
  };
}
"""

PAGE = """<!doctype html><meta charset=utf-8><title>socket floor</title><script>
RECEIVER
const q = new URLSearchParams(location.search);
const url = `ws://${location.host}/ws?deflate=${q.get("deflate")}`;
let bytes = 0;
if (q.get("worker") === "1") {
  // the worker transfers each buffer to the page, which says when it had it
  const src = receiver.toString() + "\\nlet done = null;\\n" +
    "onmessage = (ev) => { const d = done; done = null; d?.(ev.data); };\\n" +
    "receiver(" + JSON.stringify(url) +
    ", (buf, answer) => { done = answer; postMessage(buf, [buf]); });";
  const w = new Worker(URL.createObjectURL(new Blob([src], { type: "text/javascript" })));
  w.onmessage = (ev) => {
    bytes += ev.data.byteLength;
    w.postMessage(performance.timeOrigin + performance.now());
  };
} else {
  receiver(url, (buf, answer) => { bytes += buf.byteLength; answer(null); });
}
</script>""".replace("RECEIVER", RECEIVER_JS)


class Floor:
    """The server side of one run: the page's socket and the stamps of what it received."""

    def __init__(self) -> None:
        self.ws: web.WebSocketResponse | None = None
        self.connected = asyncio.Event()
        # seq -> (received_ns, best rtt ms, page_ns: a Worker's buffer in the page, or None)
        self.got: dict[int, tuple[int, float, int | None]] = {}
        self.arrived = asyncio.Event()

    async def page(self, request: web.Request) -> web.Response:
        return web.Response(text=PAGE, content_type="text/html")

    async def socket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(compress=request.query.get("deflate") == "1",
                                   max_msg_size=1 << 16)  # fmt: skip
        await ws.prepare(request)
        self.ws = ws
        self.connected.set()
        async for msg in ws:
            if msg.type != WSMsgType.TEXT:
                continue
            m = json.loads(msg.data)
            if m["type"] == "ping":
                await ws.send_str(json.dumps({"t": m["t"], "server_ns": time.monotonic_ns()}))
            elif m["type"] == "got":
                page = m.get("page_ns")
                self.got[m["seq"]] = (int(m["received_ns"]), float(m["rtt"]),
                                      None if page is None else int(page))  # fmt: skip
                self.arrived.set()
        return ws


async def one_run(payload: bytes, messages: int, period_s: float, deflate: bool,
                  worker: bool) -> dict:  # fmt: skip
    floor = Floor()
    app = web.Application()
    app.router.add_get("/", floor.page)
    app.router.add_get("/ws", floor.socket)
    runner = web.AppRunner(app, access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, "127.0.0.1", 0)
    await site.start()
    port = site._server.sockets[0].getsockname()[1]
    profile = tempfile.mkdtemp(prefix="husp-bench-chromium-")
    url = f"http://127.0.0.1:{port}/?deflate={int(deflate)}&worker={int(worker)}"
    browser = subprocess.Popen(
        [CHROMIUM, *_FLAGS["args"], f"--user-data-dir={profile}", url],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        await asyncio.wait_for(floor.connected.wait(), 60)
        await asyncio.sleep(1.0)  # the page's clock estimate settles
        ws = floor.ws
        compressed = ws.compress
        sent: dict[int, int] = {}
        body = bytearray(payload)
        for seq in range(messages):
            t_next = time.monotonic() + period_s
            body[0:4] = seq.to_bytes(4, "little")
            floor.arrived.clear()
            sent[seq] = time.monotonic_ns()
            await ws.send_bytes(bytes(body))
            try:  # one in flight, as the app: the next once this one is in
                await asyncio.wait_for(floor.arrived.wait(), 5)
            except TimeoutError:
                pass
            await asyncio.sleep(max(0.0, t_next - time.monotonic()))
        await ws.close()
        warm = [s for s in sent if s >= min(10, messages // 4) and s in floor.got]
        ms = np.array([(floor.got[s][0] - sent[s]) / 1e6 for s in warm])
        rtt = float(np.median([floor.got[s][1] for s in warm])) if warm else float("nan")
        page = np.array([(floor.got[s][2] - sent[s]) / 1e6 for s in warm
                         if floor.got[s][2] is not None])  # fmt: skip
        return {"ms": ms, "page_ms": page, "lost": messages - len(floor.got),
                "deflate": bool(compressed), "ping_rtt_ms": rtt}  # fmt: skip
    finally:
        browser.terminate()
        browser.wait(10)
        await runner.cleanup()
        shutil.rmtree(profile, ignore_errors=True)


def real_frame(cases: Path, case_id: str) -> bytes:
    """The case's image at its first target, encoded as the server sends it."""
    from husp.server import shapes
    from husp.server.frames import encode_frame
    from husp.server.library import CaseLibrary
    from husp.server.pose import Pose

    lib = CaseLibrary(cases)
    live = lib.get(case_id if case_id in lib.ids() else lib.ids()[0])
    t = live.case.targets[0].pose if live.case.targets else Pose()
    pose = Pose(x_mm=t.x_mm, y_mm=t.y_mm, roll_deg=t.roll_deg, pitch_deg=t.pitch_deg,
                yaw_deg=t.yaw_deg)  # fmt: skip
    image, header = live.frame(pose, contours=False)
    meta = shapes.frame(header, live.id, pose, time.monotonic_ns())
    return encode_frame(meta, image, "raw")


def deflate_cost(payload: bytes) -> str:
    """What permessage-deflate does to this payload (aiohttp: zlib level 1, raw deflate)."""
    import zlib

    n, t0 = 20, time.perf_counter()
    for _ in range(n):
        c = zlib.compressobj(1, zlib.DEFLATED, -15)
        out = c.compress(payload) + c.flush(zlib.Z_SYNC_FLUSH)
    t_c = (time.perf_counter() - t0) / n * 1e3
    t0 = time.perf_counter()
    for _ in range(n):
        zlib.decompressobj(-15).decompress(out)
    t_d = (time.perf_counter() - t0) / n * 1e3
    return (f"{len(payload) / 1e3:.1f} kB -> {len(out) / 1e3:.1f} kB deflated: compress "
            f"{t_c:.2f} ms, inflate {t_d:.2f} ms (zlib level 1, in this process)")  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(prog="husp bench socket_floor", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--messages", type=int, default=300, help="messages per row")
    ap.add_argument("--period-ms", type=float, default=33.3, help="at most one message each")
    ap.add_argument("--cases", type=Path, default=REPO / "cache" / "cases", help="case library")
    ap.add_argument("--case", default=DEFAULT_CASE, help="the case whose frame is sent")
    ap.add_argument("--modes", nargs="+", choices=["deflate", "plain", "worker"],
                    default=["deflate", "plain", "worker"], help="ways of receiving")  # fmt: skip
    ap.add_argument("--sizes", type=float, nargs="*", default=[], metavar="KB",
                    help="also the frame repeated or cut to each of these sizes")  # fmt: skip
    args = ap.parse_args()
    if args.messages < 20:
        ap.error("--messages: at least 20 (the first are a warm-up)")
    if any(not 0.008 <= kb <= 16000 for kb in args.sizes):
        ap.error("--sizes: each from 0.008 kB (the message's seq) to 16000 kB")
    frame = real_frame(args.cases, args.case)
    payloads = [("frame", frame), ("1 kB", frame[:1000])]
    for kb in args.sizes:
        n = int(kb * 1000)
        payloads.append((f"{kb:g} kB", (frame * (n // len(frame) + 1))[:n]))
    print("HUSP socket floor: aiohttp on loopback -> headless Chromium, one message in flight")
    print(f"  {deflate_cost(frame)}")
    print(f"{'payload':>10} {'mode':>8} {'kB':>7} {'n':>5}  sent -> received median / p99 / max"
          "  (page's ping rtt)")  # fmt: skip
    for name, payload in payloads:
        for mode in args.modes:
            run = one_run(payload, args.messages, args.period_ms / 1e3,
                          deflate=mode == "deflate", worker=mode == "worker")  # fmt: skip
            r = asyncio.run(run)
            ms = r["ms"]
            cell = (f"{np.median(ms):6.2f} / {np.percentile(ms, 99):6.2f} / {ms.max():6.2f} ms"
                    if len(ms) else "(nothing received)")  # fmt: skip
            note = "" if r["deflate"] == (mode == "deflate") else "  (deflate not negotiated!)"
            if len(r["page_ms"]):
                pm = r["page_ms"]
                note += (f"; in the page's main thread {np.median(pm):.2f} / "
                         f"{np.percentile(pm, 99):.2f} ms")  # fmt: skip
            print(f"{name:>10} {mode:>8} {len(payload) / 1e3:7.1f} {len(ms):5d}  {cell}"
                  f"  ({r['ping_rtt_ms']:.2f} ms){note}  lost {r['lost']}, "
                  f"load {os.getloadavg()[0]:.1f}", flush=True)  # fmt: skip
    print(f"({os.cpu_count()} CPUs; Chromium headless: {CHROMIUM})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
