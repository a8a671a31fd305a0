"""The server's share for honest pages while another misbehaves, on the loopback:

1. flood: a page that acknowledges every pose (a 30 Hz replay) while another client sends
   junk messages as fast as it can: the honest page's poses per second and the time
   /api/status takes, without and with the flood;
2. load: a page asks for a one-hour recording: the longest time /api/status (asked every
   50 ms) waits while the server reads it.

    husp bench server_abuse [--seconds 5] [--hours 1] [--rate 30]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import aiohttp


def write_recording(path: Path, seconds: float, rate: float) -> int:
    n = int(seconds * rate)
    with path.open("w") as f:
        f.write('{"format": "husp-session", "version": 1, "units": "mm, deg"}\n')
        for i in range(n):
            f.write(json.dumps({"t_s": round(i / rate, 6), "x_mm": i % 50, "y_mm": 0.0,
                                "roll_deg": 0.0, "pitch_deg": 0.0,
                                "yaw_deg": float(i % 90)}) + "\n")  # fmt: skip
    return n


def flooder(ws_url: str, stop) -> None:
    async def go():
        async with aiohttp.ClientSession() as s, s.ws_connect(ws_url) as ws:

            async def drain():
                async for _ in ws:
                    pass

            drainer = asyncio.create_task(drain())
            while not stop.is_set():
                await asyncio.gather(*(ws.send_str("junk") for _ in range(100)))
            drainer.cancel()

    asyncio.run(go())


async def honest_page(url: str, seconds: float) -> tuple[float, float]:
    """(poses/s received with an ack each, median /api/status time in ms)."""
    async with aiohttp.ClientSession() as s, s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
        poses = 0
        status_ms: list[float] = []
        t_end = time.monotonic() + seconds

        async def poll():
            while time.monotonic() < t_end:
                t0 = time.monotonic()
                async with s.get(url + "/api/status") as r:
                    await r.read()
                status_ms.append((time.monotonic() - t0) * 1e3)
                await asyncio.sleep(0.1)

        poller = asyncio.create_task(poll())
        while (left := t_end - time.monotonic()) > 0:
            try:
                msg = await ws.receive(timeout=left)
            except TimeoutError:
                break
            data = json.loads(msg.data)
            if data["type"] == "pose":
                poses += 1
                await ws.send_str(json.dumps({"type": "ack", "seq": data["seq"]}))
        await poller
        return poses / seconds, statistics.median(status_ms)


async def longest_stall(url: str, spec: str) -> tuple[float, float]:
    """(longest /api/status wait in ms while `spec` loads, the load's time in s)."""
    async with aiohttp.ClientSession() as s, s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
        worst = 0.0
        done = asyncio.Event()

        async def poll():
            nonlocal worst
            while not done.is_set():
                t0 = time.monotonic()
                async with s.get(url + "/api/status") as r:
                    await r.read()
                worst = max(worst, (time.monotonic() - t0) * 1e3)
                await asyncio.sleep(0.05)

        poller = asyncio.create_task(poll())
        await asyncio.sleep(0.3)
        t0 = time.monotonic()
        await ws.send_str(json.dumps({"type": "set_source", "spec": spec}))
        while True:
            data = json.loads((await ws.receive(timeout=120)).data)
            if data["type"] == "status" and data["source"]["label"] == "replay long.jsonl":
                break
            if data["type"] == "error":
                raise RuntimeError(data["message"])
        took = time.monotonic() - t0
        await asyncio.sleep(0.3)
        done.set()
        await poller
        return worst, took


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="husp bench server_abuse", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--seconds", type=float, default=5.0, help="each flood phase (5)")
    ap.add_argument("--hours", type=float, default=1.0, help="the long recording (1)")
    ap.add_argument("--rate", type=float, default=30.0, help="recordings' pose rate, Hz (30)")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp, socket.socket() as sk:
        tmp = Path(tmp)
        write_recording(tmp / "short.jsonl", 600, args.rate)
        n_long = write_recording(tmp / "long.jsonl", args.hours * 3600, args.rate)
        sk.bind(("127.0.0.1", 0))
        port = sk.getsockname()[1]
        sk.close()
        url = f"http://127.0.0.1:{port}"
        server = subprocess.Popen(
            [sys.executable, "-m", "husp.cli", "serve", "--probe", f"replay:{tmp}/short.jsonl",
             "--port", str(port), "--cases", str(tmp), "--web", str(tmp),
             "--recordings", str(tmp)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            for _ in range(300):
                try:
                    with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                        break
                except OSError:
                    time.sleep(0.1)
            quiet = asyncio.run(honest_page(url, args.seconds))
            stop = multiprocessing.Event()
            flood = multiprocessing.Process(
                target=flooder, args=(url.replace("http", "ws") + "/ws", stop)
            )
            flood.start()
            time.sleep(0.5)
            flooded = asyncio.run(honest_page(url, args.seconds))
            stop.set()
            flood.join(10)
            if flood.is_alive():
                flood.kill()
            stall, took = asyncio.run(longest_stall(url, "replay:long.jsonl"))
        finally:
            server.terminate()
            server.wait(10)

    print(f"honest page, {args.rate:g} Hz replay: {quiet[0]:.1f} poses/s, /api/status median "
          f"{quiet[1]:.1f} ms; with a flooding client: {flooded[0]:.1f} poses/s, "
          f"{flooded[1]:.1f} ms")  # fmt: skip
    print(f"opening a {args.hours:g} h recording ({n_long} poses): {took:.2f} s; the longest "
          f"/api/status meanwhile {stall:.0f} ms")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
