"""The server's life and its children's: `husp serve` stops promptly on SIGTERM and SIGINT
with a page connected (closing its WebSocket as "going away"), pages switching the source
at the same moment leave exactly one virtual probe running, and no huspd outlives the
server on any exit path (signals, SIGKILL, a port in use)."""

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import time

import aiohttp
import pytest

from husp.probe.virtual import huspd_path
from tests.server_helpers import running_server

# a hang fails the test after 90 s, not at the suite's 600 s
pytestmark = pytest.mark.timeout(90)

HUSPD = huspd_path()
needs_huspd = pytest.mark.skipif(not HUSPD.exists(), reason=f"{HUSPD} missing: make firmware")


def huspd_pids(parent: int | None = None) -> set[int]:
    """This build's huspd processes (children of `parent` only, if given)."""
    pids = set()
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/cmdline", "rb") as f:
                argv0 = f.read().split(b"\0", 1)[0].decode()
            with open(f"/proc/{d}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        if argv0 == str(HUSPD) and (parent is None or ppid == parent):
            pids.add(int(d))
    return pids


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(tmp_path, port: int, probe: str = "none") -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "husp.cli", "serve", "--probe", probe, "--port", str(port),
         "--cases", str(tmp_path), "--web", str(tmp_path), "--recordings", str(tmp_path)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


async def wait_status(session, url, pred, timeout=60.0) -> dict:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            async with session.get(url + "/api/status") as r:
                st = await r.json()
                if pred(st):
                    return st
        except aiohttp.ClientError:
            pass
        await asyncio.sleep(0.1)
    raise AssertionError("the server did not come up")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
@pytest.mark.parametrize("source", ["none", "one-row-replay", "virtual"])
async def test_serve_stops_promptly_with_a_page_connected(tmp_path, sig, source):
    """(A replay of one row, what Rec writes after a single move, once spun the loop: the
    server then ignored both signals.) With the virtual probe, its huspd ends too."""
    if source == "virtual" and not HUSPD.exists():
        pytest.skip(f"{HUSPD} missing: make firmware")
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    probe = source
    if source == "one-row-replay":
        rec = tmp_path / "one.jsonl"
        rec.write_text('{"format": "husp-session", "version": 1}\n{"t_s": 0, "x_mm": 1, '
                       '"y_mm": 2, "roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0}\n')  # fmt: skip
        probe = f"replay:{rec}"
    proc = serve(tmp_path, port, probe)
    children: set[int] = set()

    async def go():
        async with aiohttp.ClientSession() as s:
            st = await wait_status(s, url, lambda st: source != "virtual" or st["source"]["pid"])
            children.update(huspd_pids(proc.pid))
            assert source != "virtual" or children == {st["source"]["pid"]}
            async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
                assert json.loads((await ws.receive(timeout=10)).data)["type"] == "hello"
                t0 = time.monotonic()
                proc.send_signal(sig)
                while True:
                    msg = await ws.receive(timeout=10)
                    if msg.type in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED):
                        break
                assert ws.close_code == aiohttp.WSCloseCode.GOING_AWAY
                while proc.poll() is None and time.monotonic() - t0 < 10:
                    await asyncio.sleep(0.05)
                return time.monotonic() - t0

    try:
        took = await go()
        assert proc.poll() is not None, "husp serve still running 10 s after the signal"
        assert took < 5.0, f"husp serve took {took:.1f} s to stop"
        assert proc.returncode == 0, proc.stderr.read()
        assert not (huspd_pids() & children), "huspd outlived the server"
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


@needs_huspd
async def test_pages_switching_the_source_at_once_leave_one_virtual_probe(tmp_path):
    """Ten pages ask for the virtual probe at the same moment: one huspd runs, the hub holds
    it, and none is left once the server stops."""

    async def go():
        async with running_server(tmp_path) as (url, hub), aiohttp.ClientSession() as s:
            ws_url = url.replace("http", "ws") + "/ws"
            pages = [await s.ws_connect(ws_url) for _ in range(10)]
            msg = json.dumps({"type": "set_source", "spec": "virtual"})
            await asyncio.gather(*(ws.send_str(msg) for ws in pages))
            # then some of them switch away and back, racing again
            await asyncio.gather(
                *(ws.send_str(json.dumps({"type": "set_source", "spec": spec}))
                  for ws, spec in zip(pages, ["none", "virtual"] * 5, strict=True))
            )  # fmt: skip
            for ws in pages:  # every set_source handled once each page's pong is back
                await ws.send_str(json.dumps({"type": "ping", "t_page_ms": 0}))
                while json.loads((await ws.receive(timeout=30)).data)["type"] != "pong":
                    pass
            t0 = time.monotonic()
            while hub.source.kind != "virtual" or hub.source.probe is None:
                assert time.monotonic() - t0 < 30, hub.source.status()
                await asyncio.sleep(0.05)
            await asyncio.sleep(1.0)  # a daemon started late by a superseded source shows up
            running = huspd_pids(os.getpid())
            assert running == {hub.source.probe.process.pid}
            for ws in pages:
                await ws.close()
        return running

    pids = await go()
    time.sleep(0.2)
    assert not (huspd_pids() & pids), "huspd outlived the server"
    assert not huspd_pids(os.getpid())


@needs_huspd
async def test_no_huspd_outlives_a_killed_server(tmp_path):
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = serve(tmp_path, port, probe="virtual")

    async def go():
        async with aiohttp.ClientSession() as s:
            st = await wait_status(s, url, lambda st: st["source"].get("pid"))
            return st["source"]["pid"]

    try:
        pid = await go()
        assert pid in huspd_pids(proc.pid)
        proc.kill()  # SIGKILL: no clean-up runs; the kernel tells huspd (PR_SET_PDEATHSIG)
        proc.wait()
        t0 = time.monotonic()
        while pid in huspd_pids() and time.monotonic() - t0 < 5:
            time.sleep(0.05)
        assert pid not in huspd_pids(), "huspd outlived the killed server"
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


@needs_huspd
def test_a_port_in_use_is_a_clear_error_and_starts_nothing(tmp_path):
    before = huspd_pids()
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = serve(tmp_path, port, probe="virtual")
        try:
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 2, err
    assert "cannot listen" in err and "in use" in err
    assert "Traceback" not in err
    time.sleep(0.5)
    assert huspd_pids() <= before, "a huspd was left running"
