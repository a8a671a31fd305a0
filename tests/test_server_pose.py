"""The live pose on a real loopback server: the newest pose wins (a page that is busy gets
the latest pose next, never the backlog), and recordings replay what was recorded."""

import asyncio
import json

import aiohttp
import pytest

from husp.server.pose import PoseSlot
from husp.server.sources import Recorder, ReplaySource, read_recording

# a hang fails the test after 30 s, not at the suite's 600 s
pytestmark = pytest.mark.timeout(30)


async def next_of(ws, kind: str) -> dict:
    while True:
        msg = await ws.receive(timeout=5)
        assert msg.type == aiohttp.WSMsgType.TEXT, msg
        data = json.loads(msg.data)
        if data["type"] == kind:
            return data


async def test_newest_pose_wins(server):
    url, hub = server
    async with aiohttp.ClientSession() as s:
        hub.ack_timeout_s = 60.0  # only our ack may release the next pose
        async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
            first = await next_of(ws, "pose")  # the server now waits for our ack
            for i in range(1, 51):
                await ws.send_str(
                    json.dumps({"type": "orient", "roll_deg": 0, "pitch_deg": 0, "yaw_deg": i})
                )
            await ws.send_str(json.dumps({"type": "ping", "t_page_ms": 0}))
            await next_of(ws, "pong")  # all 50 updates have been handled
            newest = hub.slot.pose
            assert newest.yaw_deg == 50
            await ws.send_str(json.dumps({"type": "drawn", "seq": first["seq"]}))
            nxt = await next_of(ws, "pose")
            # not the pose after the first one, but the newest: 49 stale poses skipped
            assert nxt["seq"] == newest.seq
            assert nxt["pose"]["yaw_deg"] == 50


async def test_a_page_that_never_acknowledges_still_gets_the_newest_pose(server):
    url, hub = server
    async with aiohttp.ClientSession() as s:
        async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
            await next_of(ws, "pose")
            for i in range(1, 11):
                hub.slot.update("test", yaw_deg=float(i))
            msg = await next_of(ws, "pose")  # after the ack time-out
            assert msg["pose"]["yaw_deg"] == 10


async def test_recording_replays_the_same_poses(tmp_path):
    slot = PoseSlot()
    rec = Recorder(tmp_path / "s.jsonl")
    slot.listeners.append(rec.write)
    for i in range(20):
        slot.update("test", x_mm=i * 1.5, y_mm=-i, roll_deg=i / 2, pitch_deg=0, yaw_deg=i)
        await asyncio.sleep(0.002)
    rec.close()
    rows = read_recording(tmp_path / "s.jsonl")
    assert len(rows) == 20 and rows[-1]["x_mm"] == pytest.approx(28.5)
    replay_slot = PoseSlot()
    seen = []
    replay_slot.listeners.append(seen.append)
    src = ReplaySource(replay_slot, tmp_path / "s.jsonl", loop=False)
    task = asyncio.create_task(src.run())
    while src.state != "ended":
        await asyncio.sleep(0.01)
    task.cancel()
    assert [p.yaw_deg for p in seen] == [float(i) for i in range(20)]
    assert seen[-1].x_mm == pytest.approx(28.5)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "not a HUSP session recording"),
        ('{"format": "husp-session", "version": 9}\n', "version 9 unsupported"),
        ('{"format": "husp-session", "version": 1}\n{"t_s": 0}\n', ":2: bad row"),
        ('{"format": "husp-session", "version": 1}\n', "holds no poses"),
    ],
)
def test_bad_recordings_are_refused_with_the_line(tmp_path, text, message):
    p = tmp_path / "bad.jsonl"
    p.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_recording(p)


async def test_the_page_records_a_session_and_replays_it(server, tmp_path):
    url, hub = server
    async with aiohttp.ClientSession() as s:
        async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
            await ws.send_str(json.dumps({"type": "record", "on": True}))
            st = await next_of(ws, "status")
            while not st["recording"]:
                st = await next_of(ws, "status")
            for i in range(5):
                await ws.send_str(json.dumps({"type": "pad", "x_mm": i, "y_mm": -i}))
            await ws.send_str(json.dumps({"type": "ping", "t_page_ms": 0}))
            await next_of(ws, "pong")
            await ws.send_str(json.dumps({"type": "record", "on": False}))
            while (await next_of(ws, "status"))["recording"]:
                pass
            name = st["recording"]
            rows = read_recording(tmp_path / "recordings" / name)
            assert [r["x_mm"] for r in rows][-5:] == [0, 1, 2, 3, 4]
            # the page may replay what was recorded here, by name only
            await ws.send_str(json.dumps({"type": "set_source", "spec": f"replay:{name}"}))
            while (await next_of(ws, "status"))["source"]["kind"] != "replay":
                pass
            assert hub.source.drives_pad


def test_a_failing_pose_listener_does_not_stop_the_source():
    """A listener that raises (a recorder meeting a bug) is logged and removed; the pose
    goes on being updated, and the other listeners still see every pose."""
    slot = PoseSlot()
    seen = []

    def broken(_pose):
        raise OSError("disk on fire")

    slot.listeners += [broken, seen.append]
    for i in range(3):
        slot.update("test", yaw_deg=float(i))
    assert slot.pose.yaw_deg == 2.0
    assert [p.yaw_deg for p in seen] == [0.0, 1.0, 2.0]
    assert slot.listeners == [seen.append]
