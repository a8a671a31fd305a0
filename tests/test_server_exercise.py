"""Exercises through the real server on loopback (husp/server/exercise.py): a practice
find-the-view that ends itself once held, an exam judged at the declaration, an identify
scored by the label under the click, the attempts in the history over HTTP, and the replay
of a stored attempt onto its case (docs/assessment.md §5)."""

import asyncio
import json

import aiohttp
import pytest

from husp.assess.db import History
from husp.server.frames import decode_frame
from tests.server_helpers import running_server
from tests.test_server_case import library

pytestmark = pytest.mark.timeout(60)


async def until(ws, pred, ack=True) -> dict:
    """Messages (frames acknowledged) until one satisfies pred; that one."""
    while True:
        msg = await ws.receive(timeout=10)
        if msg.type == aiohttp.WSMsgType.BINARY:
            meta, _ = decode_frame(msg.data)
            if ack:
                await ws.send_json({"type": "ack", "seq": meta["seq"]})
            if pred(meta):
                return meta
            continue
        assert msg.type == aiohttp.WSMsgType.TEXT, msg
        data = json.loads(msg.data)
        if pred(data):
            return data


def is_exercise(state):
    return lambda m: m.get("type") == "exercise" and m["state"] == state


async def page(s, url):
    ws = await s.ws_connect(url.replace("http", "ws") + "/ws")
    await ws.send_json({"type": "select_case", "id": "tiny"})
    await until(ws, lambda m: m.get("type") == "case")
    await ws.send_json({"type": "options", "target": "t1"})
    return ws


async def test_find_view_practice_exam_and_identify_are_judged_and_stored(tmp_path):
    async with running_server(tmp_path, cases=library(tmp_path)) as (url, hub):
        async with aiohttp.ClientSession(headers={"Origin": url}) as s:
            ws = await page(s, url)
            await ws.send_json({"type": "pad", "x_mm": -12.0, "y_mm": 0.0})
            await until(ws, lambda m: m.get("type") == "frame" and m["pose"]["x_mm"] == -12.0)
            # practice: slide onto the target, hold still; the attempt ends by itself
            start = {"type": "exercise_start", "exercise": "find_view", "mode": "practice",
                     "trainee": "ana", "target": "t1", "hold_s": 0.5}  # fmt: skip
            await ws.send_json(start)
            running = await until(ws, is_exercise("running"))
            assert running["question"] is None and running["hold_s"] == 0.5
            for x in (-9.0, -6.0, -3.0, -1.5):
                await ws.send_json({"type": "pad", "x_mm": x, "y_mm": 0.0})
                await asyncio.sleep(0.05)
            done = await until(ws, is_exercise("done"))
            assert done["passed"] is True and 50 < done["score"] <= 100
            m = done["metrics"]
            assert m["path_length_mm"] == pytest.approx(10.5)
            assert m["time_to_held_green_s"] >= 0.5 and m["final_distance_mm"] == 0.0
            # exam, declared away from the target: not passed; declared on it: passed
            await ws.send_json({**start, "mode": "exam"})
            await until(ws, is_exercise("running"))
            await ws.send_json({"type": "pad", "x_mm": -10.0, "y_mm": 0.0})
            await until(ws, lambda m: m.get("type") == "frame" and m["pose"]["x_mm"] == -10.0)
            await ws.send_json({"type": "exercise_declare"})
            failed = await until(ws, is_exercise("done"))
            assert failed["passed"] is False and failed["score"] == 0
            await ws.send_json({**start, "mode": "exam"})
            await until(ws, is_exercise("running"))
            await ws.send_json({"type": "pad", "x_mm": -1.5, "y_mm": 0.0})
            await until(ws, lambda m: m.get("type") == "frame" and m["target"]["state"] == "at")
            await ws.send_json({"type": "exercise_declare"})
            passed = await until(ws, is_exercise("done"))
            assert passed["passed"] is True
            # identify: the nerve is asked for; a click beside it is wrong, on it right
            ask = {**start, "exercise": "identify"}
            await ws.send_json(ask)
            q = await until(ws, is_exercise("running"))
            assert q["question"] == "nerve"
            await ws.send_json({"type": "options", "contours": True, "target": "t1"})
            frame = await until(ws, lambda m: m.get("type") == "frame" and m.get("contours"))
            [nerve] = [c for c in frame["contours"] if c["name"] == "nerve"]
            pts = [p for line in nerve["polylines"] for p in line]
            col = sum(p[0] for p in pts) / len(pts)
            row = sum(p[1] for p in pts) / len(pts)
            await ws.send_json({"type": "exercise_answer", "col": 0, "row": 0})
            wrong = await until(ws, is_exercise("done"))
            assert wrong["passed"] is False and wrong["answer"] is None
            await ws.send_json(ask)
            await until(ws, is_exercise("running"))
            await ws.send_json({"type": "exercise_answer", "col": col, "row": row})
            right = await until(ws, is_exercise("done"))
            assert right["passed"] is True and right["answer"] == "nerve"
            assert right["metrics"]["identification_correct"] == 1.0
            assert right["metrics"]["response_time_s"] > 0
            # bad starts are refused with the reason
            for bad, why in [
                ({**start, "exercise": "quiz"}, "'exercise' must be one of"),
                ({**start, "trainee": ""}, "trainee: is empty"),
                ({**start, "target": "nope"}, "no target 'nope'"),
                ({**start, "hold_s": -1}, "'hold_s' must be a number"),
            ]:
                await ws.send_json(bad)
                err = await until(ws, lambda m: m.get("type") == "error")
                assert why in err["message"], err
            await ws.close()

            # the history over HTTP, and in the file
            async with s.get(url + "/api/attempts?trainee=ana") as r:
                got = (await r.json())["attempts"]
            assert [(a["exercise"], a["mode"], a["passed"]) for a in got] == [
                ("find_view", "practice", True),
                ("find_view", "exam", False),
                ("find_view", "exam", True),
                ("identify", "practice", False),
                ("identify", "practice", True),
            ]
            async with s.get(url + f"/api/attempts/{done['attempt']}") as r:
                detail = await r.json()
            assert detail["track"][-1]["state"] == "at"
            assert [e["state"] for e in detail["events"] if e["event"] == "target"][-1] == "at"
            async with s.get(url + "/api/attempts/9999") as r:
                assert r.status == 404
            async with s.get(url + "/api/trainees") as r:
                assert (await r.json())["trainees"] == [{"name": "ana", "attempts": 5}]
            with History(hub.history_path) as h:
                assert h.integrity() == "ok" and len(h.attempts()) == 5

            # the stored attempt replayed: a page showing no case is given the attempt's
            ws = await s.ws_connect(url.replace("http", "ws") + "/ws")
            await ws.send_json({"type": "set_source", "spec": f"attempt:{done['attempt']}"})
            opened = await until(ws, lambda m: m.get("type") == "case")
            assert opened == {"type": "case", "id": "tiny", "target": "t1"}
            await until(ws, lambda m: m.get("type") == "frame" and m["pose"]["x_mm"] == -1.5)
            await ws.send_json({"type": "set_source", "spec": "attempt:777"})
            err = await until(ws, lambda m: m.get("type") == "error")
            assert "no attempt 777" in err["message"]
            await ws.close()
