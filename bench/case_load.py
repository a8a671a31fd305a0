"""`husp bench case_load`: how long the server's event loop stalls while a case loads.

Runs the real server (`husp serve --probe none`) on a loopback port with a case library,
keeps a WebSocket pinging it every 5 ms (the loop answers each `ping` with a `pong`), and
opens each case the way the page does: `GET /api/cases/ID` (the case is loaded), then its
anatomy index and meshes (marching cubes), then `select_case`. Printed per case: how long
loading the case and building its meshes took, and the longest ping round trip meanwhile
— the worst stall another page would see. `--python` runs another checkout's server (e.g. before
a change).

    husp bench case_load [--cases DIR] [--python PYTHON]
"""

import argparse
import asyncio
import json
import socket
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def measure(url: str, ids: list[str]) -> list[tuple[str, float, float, float]]:
    import aiohttp

    rtts: list[tuple[float, float]] = []  # (time sent, round trip ms)
    stop = asyncio.Event()

    async with aiohttp.ClientSession() as s, s.ws_connect(url.replace("http", "ws") + "/ws") as ws:

        async def pinger():
            while not stop.is_set():
                t = time.perf_counter()
                await ws.send_str(json.dumps({"type": "ping", "t_page_ms": t * 1e3}))
                while True:
                    msg = await ws.receive()
                    if msg.type != aiohttp.WSMsgType.TEXT:
                        if msg.type == aiohttp.WSMsgType.BINARY:
                            continue
                        return
                    m = json.loads(msg.data)
                    if m.get("type") == "pong" and m.get("t_page_ms") == t * 1e3:
                        break
                rtts.append((t, (time.perf_counter() - t) * 1e3))
                await asyncio.sleep(0.005)

        task = asyncio.create_task(pinger())
        await asyncio.sleep(1.0)
        idle = max(r for _, r in rtts)
        out = []
        for cid in ids:
            t0 = time.perf_counter()
            async with s.get(f"{url}/api/cases/{cid}") as r:
                await r.read()
            tm = time.perf_counter()
            async with s.get(f"{url}/api/cases/{cid}/anatomy") as r:
                index = await r.json() if r.status == 200 else {"meshes": []}
            for m in index["meshes"]:
                async with s.get(f"{url}/api/cases/{cid}/{m['url']}") as r:
                    await r.read()
            t1 = time.perf_counter()
            await asyncio.sleep(0.05)

            def worst(a, b):
                return max((r for t, r in rtts if a - 0.05 <= t <= b), default=float("nan"))

            out.append((cid, (tm - t0) * 1e3, worst(t0, tm), (t1 - tm) * 1e3, worst(tm, t1), idle))
        stop.set()
        await task
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="husp bench case_load", description=__doc__.split("\n")[0])
    p.add_argument("--cases", default=str(REPO / "cache" / "cases"))
    p.add_argument("--python", default=sys.executable, help="the server's Python")
    args = p.parse_args(argv)
    cases = Path(args.cases)
    ids = [json.loads(m.read_text())["id"] for m in sorted(cases.glob("*/case.json"))]
    if not ids:
        print(f"husp bench case_load: no cases in {cases} (husp cases build --out DIR)")
        return 1
    port = free_port()
    cmd = [
        args.python,
        "-P",  # not the current folder's husp: the one that Python has installed
        "-c",
        "import sys; from husp.cli import main; sys.exit(main())",
        "serve",
        "--probe",
        "none",
        "--port",
        str(port),
    ]
    server = subprocess.Popen(
        [*cmd, "--cases", str(cases)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        for line in server.stdout:
            if "Open http" in line:
                break
        time.sleep(0.3)
        rows = asyncio.run(measure(f"http://127.0.0.1:{port}", ids))
    finally:
        server.terminate()
        server.wait(10)
    print(f"server: {args.python}; idle ping round trip at most {rows[0][-1]:.1f} ms")
    print(
        "| case | loading the case | longest ping meanwhile | its meshes | longest ping meanwhile |"
    )
    print("| --- | --- | --- | --- | --- |")
    for cid, dt, worst, dm, worst_m, _ in rows:
        print(f"| {cid} | {dt:.0f} ms | {worst:.0f} ms | {dm:.0f} ms | {worst_m:.0f} ms |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
