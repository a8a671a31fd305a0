"""Recording and replay under bad conditions: recordings that never overwrite each other,
a disk that fills while recording (an injected ENOSPC, with a probe on a pseudo-terminal
streaming meanwhile), files cut mid-line, replays whose time stamps stand still, and
recordings that are not what they claim to be."""

import asyncio
import errno
import json
import os
import stat
import subprocess
import sys
import threading

import aiohttp
import pytest

from husp.server import sources
from husp.server.pose import PoseSlot
from husp.server.sources import ReplaySource, read_recording
from tests.serial_helpers import FakeLine, attitude, wait_until
from tests.server_helpers import running_server

# a hang fails the test after 60 s, not at the suite's 600 s
pytestmark = pytest.mark.timeout(60)

HEADER = '{"format": "husp-session", "version": 1}\n'


def row(t, x=0.0):
    return json.dumps({"t_s": t, "x_mm": x, "y_mm": 0, "roll_deg": 0, "pitch_deg": 0,
                       "yaw_deg": 0}) + "\n"  # fmt: skip


async def next_of(ws, kind: str) -> dict:
    while True:
        msg = await ws.receive(timeout=10)
        assert msg.type == aiohttp.WSMsgType.TEXT, msg
        data = json.loads(msg.data)
        if data["type"] == kind:
            return data


async def status_until(ws, pred) -> dict:
    while not pred(st := await next_of(ws, "status")):
        pass
    return st


class Spun(BaseException):
    """Raised from a pose listener when a replay publishes without end (not an Exception:
    the pose slot must not swallow it)."""


@pytest.mark.parametrize(
    "times",
    [[0.0], [1.0, 1.0, 1.0, 1.0], [5.0, 4.0, 3.0, 2.0], [0.0, 0.0, 0.0, 0.5]],
    ids=["one-row", "equal", "backward", "standing-then-forward"],
)
async def test_a_replay_whose_time_stands_still_waits_between_poses(tmp_path, times):
    """The Rec button after one move writes one row; such a file, or one with equal or
    backward t_s, once made the replay loop publish without ever awaiting (100 % CPU, the
    server deaf to signals)."""
    path = tmp_path / "still.jsonl"
    path.write_text(HEADER + "".join(row(t, i) for i, t in enumerate(times)))

    slot = PoseSlot()
    seen = [0]

    def count(_pose):
        seen[0] += 1
        if seen[0] > 5000:
            raise Spun

    slot.listeners.append(count)
    src = ReplaySource(slot, path)
    task = asyncio.create_task(src.run())
    ticks = 0
    for _ in range(10):  # the loop stays free for others while the replay runs
        await asyncio.sleep(0.05)
        ticks += 1
    task.cancel()
    with pytest.raises(asyncio.CancelledError):
        await task
    assert ticks == 10
    # 0.5 s of replay: at most a pose per ms (MIN_STEP_S), in practice ~30/s per loop
    assert 1 <= seen[0] <= 600


@pytest.mark.parametrize(
    "text, message",
    [
        (
            HEADER + row(0) + '{"t_s": NaN, "x_mm": 0, "y_mm": 0, "roll_deg": 0, '
            '"pitch_deg": 0, "yaw_deg": 0}\n' + row(1),
            ":3: bad row",
        ),
        (HEADER + row(0).replace('"x_mm": 0.0', '"x_mm": Infinity') + row(1), ":2: bad row"),
        (HEADER + row(0).replace('"x_mm": 0.0', '"x_mm": "nan"') + row(1), ":2: bad row"),
        (HEADER + "[" * 3000 + "]" * 3000 + "\n" + row(1), ":2: bad row"),
        (HEADER + "[" * 100000 + "\n" + row(1), ":2: bad row"),
        ("[" * 3000 + "]" * 3000 + "\n", ":1: not a HUSP session recording"),
        (HEADER + row(0) + "{not json\n" + row(1), ":3: bad row"),
    ],
    ids=["nan-t", "inf-value", "nan-string", "nested", "huge-line", "nested-header", "mid"],
)
def test_bad_rows_are_refused_with_the_line(tmp_path, text, message):
    p = tmp_path / "bad.jsonl"
    p.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_recording(p)


def test_a_recording_cut_mid_line_replays_up_to_the_cut(tmp_path):
    p = tmp_path / "cut.jsonl"
    p.write_text(HEADER + row(0, 1) + row(0.1, 2) + row(0.2, 3)[:17])
    from husp.server.sources import load_recording

    rows, note = load_recording(p)
    assert [r["x_mm"] for r in rows] == [1, 2]
    assert "line 4 cut short" in note
    src = ReplaySource(PoseSlot(), p)
    assert "cut short" in src.status()["detail"]


def test_serve_refuses_a_nested_recording_without_a_traceback(tmp_path):
    p = tmp_path / "nested.jsonl"
    p.write_text(HEADER + "[" * 50000 + "]" * 50000 + "\n")
    out = subprocess.run(
        [sys.executable, "-m", "husp.cli", "serve", "--probe", f"replay:{p}", "--port", "0",
         "--cases", str(tmp_path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert ":2: bad row" in out.stderr and "Traceback" not in out.stderr


async def test_two_recordings_in_the_same_second_keep_both(server, tmp_path):
    url, hub = server
    async with aiohttp.ClientSession() as s:
        async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
            names = []
            for n in (100, 3):
                await ws.send_str(json.dumps({"type": "record", "on": True}))
                st = await status_until(ws, lambda st: st["recording"] not in (None, *names))
                names.append(st["recording"])
                for i in range(n):
                    await ws.send_str(json.dumps({"type": "pad", "x_mm": i, "y_mm": 0}))
            await ws.send_str(json.dumps({"type": "record", "on": False}))
            await status_until(ws, lambda st: st["recording"] is None)
    assert names[0] != names[1]
    counts = [len(read_recording(tmp_path / "recordings" / n)) for n in names]
    assert counts == [100, 3]


def test_a_recordings_folder_that_is_a_file_is_a_clear_error_not_a_hang(tmp_path):
    """mkdir(exist_ok=True) raises FileExistsError for a file of that name, which the
    name-clash loop took for a taken file name: Rec spun the event loop for ever."""
    folder = tmp_path / "recordings"
    folder.write_text("not a folder\n")
    result: list = []

    def attempt() -> None:
        try:
            sources.new_recorder(folder)
        except OSError as e:
            result.append(e)

    worker = threading.Thread(target=attempt, daemon=True)
    worker.start()
    worker.join(5.0)
    assert not worker.is_alive(), "new_recorder loops on a folder that is a file"
    assert isinstance(result[0], NotADirectoryError), result
    assert folder.read_text() == "not a folder\n"


class FullDisk:
    """os.write to files as a disk that fills after `room` more bytes: the write that
    reaches the limit writes what fits, the next raises ENOSPC."""

    def __init__(self, monkeypatch, room: int):
        self.room = room
        self.real = os.write
        monkeypatch.setattr(sources.os, "write", self)

    def __call__(self, fd, data):
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # the pty, a pipe: not on the disk
            return self.real(fd, data)
        if self.room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = self.real(fd, bytes(data[: self.room]))
        self.room -= n
        return n


async def test_a_full_disk_stops_the_recording_cleanly_and_the_probe_goes_on(tmp_path, monkeypatch):
    line = FakeLine(tmp_path / "probe")
    stop = threading.Event()

    os.set_blocking(line.master, False)

    def stream():  # the probe: 500 attitude frames a second while the disk fills
        i = 0
        while not stop.is_set():
            try:
                line.send(attitude(float(i % 90), 0.0, 0.0))
            except OSError:
                pass
            i += 1
            stop.wait(0.002)

    async with (
        running_server(tmp_path, probe=str(tmp_path / "probe")) as (url, hub),
        aiohttp.ClientSession() as s,
    ):
        await wait_until(lambda: hub.source.port_open)
        streamer = threading.Thread(target=stream, daemon=True)
        streamer.start()
        try:
            await wait_until(lambda: hub.source.state == "connected")
            async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
                disk = FullDisk(monkeypatch, room=20000)  # the header and ~200 poses
                await ws.send_str(json.dumps({"type": "record", "on": True}))
                st = await status_until(ws, lambda st: st["recording"])
                name = st["recording"]
                st = await status_until(ws, lambda st: st["recording_error"])
                assert st["recording"] is None
                assert "No space left on device" in st["recording_error"]
                assert "poses kept" in st["recording_error"]
                # the probe source lives on: poses keep coming
                seq = hub.slot.pose.seq
                await wait_until(lambda: hub.slot.pose.seq > seq + 20)
                assert hub.source.state == "connected"
                # what was written is whole lines, and replays
                rows = read_recording(tmp_path / "recordings" / name)
                assert 100 < len(rows) < 250
                assert (tmp_path / "recordings" / name).read_bytes().endswith(b"\n")
                # Rec can be stopped (nothing to stop), and started again once there is room
                await ws.send_str(json.dumps({"type": "record", "on": False}))
                await ws.send_str(json.dumps({"type": "record", "on": True}))
                err = await next_of(ws, "error")
                assert "cannot record" in err["message"]  # the disk is still full
                disk.room = 10**9
                await ws.send_str(json.dumps({"type": "record", "on": True}))
                st = await status_until(ws, lambda st: st["recording"])
                assert st["recording_error"] is None
                await wait_until(lambda: hub.recorder.count > 50)
                await ws.send_str(json.dumps({"type": "record", "on": False}))
                st = await status_until(ws, lambda st: st["recording"] is None)
                assert st["recording_error"] is None
                assert len(read_recording(tmp_path / "recordings" / name)) == len(rows)
        finally:
            stop.set()
            streamer.join()
