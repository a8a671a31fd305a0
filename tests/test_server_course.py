"""A course served to the app (`husp serve --course`, husp/server/course.py), the name-the-
structure exercise and the attempt kept when its page closes, through the real server on
loopback with the tiny case (docs/assessment.md §5, §7, §8)."""

import asyncio
import subprocess
import sys

import aiohttp
import pytest

from husp.assess.course import load_course
from husp.assess.db import History
from husp.cases import ProbePose, Structure, Target, save_case
from tests.cases_fixtures import tiny_case
from tests.server_helpers import running_server
from tests.test_server_exercise import is_exercise, until

pytestmark = pytest.mark.timeout(60)

COURSE = """
title = "Tiny course"
[[step]]
case = "tiny"
target = "t1"
standard = { metric = "path_length_mm", cut = 8.0, lower_is_better = true }
[[step]]
case = "tiny"
target = "t1"
exercise = "name_structure"
"""


def library(tmp_path):
    """The tiny case with a second structure, one without a label (offered as a choice,
    never highlighted)."""
    root = tmp_path / "cases"
    case = tiny_case()
    case.structures = [*case.structures, Structure("tendon", "tendon", "#88ccff", None)]
    case.targets = [Target("t1", "Nerve in short axis", ProbePose(-1.5, 0.0), 2.0, 5.0, ["nerve"])]
    save_case(case, root / "tiny")
    return root


async def open_page(s, url):
    ws = await s.ws_connect(url.replace("http", "ws") + "/ws")
    await ws.send_json({"type": "select_case", "id": "tiny"})
    await until(ws, lambda m: m.get("type") == "case")
    await ws.send_json({"type": "options", "target": "t1"})
    return ws


async def move(ws, x):
    await ws.send_json({"type": "pad", "x_mm": x, "y_mm": 0.0})
    await until(ws, lambda m: m.get("type") == "frame" and m["pose"]["x_mm"] == x)


async def standing(s, url, trainee="ana"):
    async with s.get(url + f"/api/course?trainee={trainee}") as r:
        assert r.status == 200
        return (await r.json())["course"]


START = {"type": "exercise_start", "exercise": "find_view", "mode": "practice",
         "trainee": "ana", "target": None, "hold_s": 0.3}  # fmt: skip


async def test_a_course_orders_locks_and_judges_steps_by_their_standard(tmp_path):
    course_file = tmp_path / "course.toml"
    course_file.write_text(COURSE)
    async with running_server(tmp_path, cases=library(tmp_path)) as (url, hub):
        hub.course = load_course(course_file)
        async with aiohttp.ClientSession(headers={"Origin": url}) as s:
            got = await standing(s, url)
            assert got["title"] == "Tiny course" and got["mastery_run"] == 2
            assert [(st["unlocked"], st["mastered"]) for st in got["steps"]] == [
                (True, False),
                (False, False),
            ]
            assert got["steps"][0]["standard"]["text"] == "passed and path_length_mm ≤ 8"
            ws = await open_page(s, url)
            # under a course a start names its step; a locked step is refused with the reason
            for bad, why in [
                (START, "'step' must be 0–1"),
                ({**START, "step": 2}, "'step' must be 0–1"),
                ({**START, "step": 1}, "step 2 is locked: master step 1 first"),
            ]:
                await ws.send_json(bad)
                err = await until(ws, lambda m: m.get("type") == "error")
                assert why in err["message"], err
            # step 1: a pass of the exercise over a long path fails the step's cut (8 mm)
            verdicts = []
            for start_x in (-12.0, -6.0, -6.0):
                await move(ws, start_x)
                await ws.send_json({**START, "step": 0, "exercise": "identify"})  # overridden
                running = await until(ws, is_exercise("running"))
                assert (running["step"], running["exercise"]) == (0, "find_view")
                await move(ws, -1.5)
                done = await until(ws, is_exercise("done"))
                assert done["passed"] is True
                verdicts.append(done["step_passed"])
                if len(verdicts) == 2:  # one step pass so far: not mastered, step 2 locked
                    assert not (await standing(s, url))["steps"][1]["unlocked"]
            assert verdicts == [False, True, True]
            got = await standing(s, url)
            assert got["steps"][0]["mastered"] and got["steps"][1]["unlocked"]
            assert [v["passed"] for v in got["steps"][0]["verdicts"]] == verdicts
            assert (await standing(s, url, "bo"))["steps"][1]["unlocked"] is False

            # step 2, name the structure: its contour comes with every frame (contours off)
            await ws.send_json({**START, "step": 1})
            ask = await until(ws, is_exercise("running"))
            assert ask["exercise"] == "name_structure"
            assert ask["question"] == "nerve" and ask["choices"] == ["nerve", "tendon"]
            await ws.send_json({"type": "pad", "x_mm": -1.6, "y_mm": 0.0})
            frame = await until(
                ws, lambda m: m.get("type") == "frame" and m["pose"]["x_mm"] == -1.6
            )
            assert [c["name"] for c in frame["contours"]] == ["nerve"]
            await ws.send_json({"type": "exercise_answer", "structure": "bone"})
            err = await until(ws, lambda m: m.get("type") == "error")
            assert "'structure' must be one of the choices" in err["message"]
            await ws.send_json({"type": "exercise_answer", "structure": "tendon"})
            wrong = await until(ws, is_exercise("done"))
            assert wrong["passed"] is False and wrong["step_passed"] is False
            assert wrong["answer"] == "tendon" and wrong["metrics"]["identification_correct"] == 0
            await ws.send_json({**START, "step": 1})
            await until(ws, is_exercise("running"))
            await ws.send_json({"type": "exercise_answer", "structure": "nerve"})
            right = await until(ws, is_exercise("done"))
            assert (
                right["passed"] is True and right["step_passed"] is True and right["score"] == 100
            )
            assert right["metrics"]["response_time_s"] >= 0
            # once the attempt ended the frames carry no contours again (none were asked for)
            await ws.send_json({"type": "pad", "x_mm": -1.7, "y_mm": 0.0})
            frame = await until(
                ws, lambda m: m.get("type") == "frame" and m["pose"]["x_mm"] == -1.7
            )
            assert "contours" not in frame or not frame["contours"]
            await ws.close()
        with History(hub.history_path) as h:
            stored = h.attempts(trainee="ana")
            detail = h.attempt(right["attempt"])
        assert [a["exercise"] for a in stored] == ["find_view"] * 3 + ["name_structure"] * 2
        assert detail["events"][0] == {
            "event": "question",
            "structure": "nerve",
            "choices": ["nerve", "tendon"],
        }


async def test_without_a_course_a_step_is_refused_and_any_exercise_starts(tmp_path):
    async with running_server(tmp_path, cases=library(tmp_path)) as (url, _):
        async with aiohttp.ClientSession(headers={"Origin": url}) as s:
            assert await standing(s, url) is None
            ws = await open_page(s, url)
            await ws.send_json({**START, "step": 0})
            err = await until(ws, lambda m: m.get("type") == "error")
            assert "no course is served" in err["message"]
            await move(ws, -1.5)  # the nerve in view
            await ws.send_json({**START, "exercise": "name_structure"})
            ask = await until(ws, is_exercise("running"))
            assert ask["step"] is None and ask["choices"] == ["nerve", "tendon"]
            await ws.close()


async def test_name_structure_where_no_structure_is_in_view_is_refused(tmp_path):
    async with running_server(tmp_path, cases=library(tmp_path)) as (url, _):
        async with aiohttp.ClientSession(headers={"Origin": url}) as s:
            ws = await open_page(s, url)
            await move(ws, 15.0)  # far from the nerve
            await ws.send_json({**START, "exercise": "name_structure"})
            err = await until(ws, lambda m: m.get("type") == "error")
            assert "no structure in the image here" in err["message"]
            await ws.close()


async def test_an_attempt_whose_page_closes_is_kept_as_abandoned(tmp_path):
    async with running_server(tmp_path, cases=library(tmp_path)) as (url, hub):
        async with aiohttp.ClientSession(headers={"Origin": url}) as s:
            ws = await open_page(s, url)
            await move(ws, -12.0)
            await ws.send_json({**START, "hold_s": 5.0})
            await until(ws, is_exercise("running"))
            await move(ws, -8.0)
            await ws.close()  # the page goes away mid-attempt
        for _ in range(100):  # the server stores it as the socket ends
            with History(hub.history_path) as h:
                stored = h.attempts(trainee="ana")
            if stored:
                break
            await asyncio.sleep(0.05)
        [kept] = stored
        assert kept["passed"] is False and kept["score"] == 0
        with History(hub.history_path) as h:
            detail = h.attempt(kept["id"])
        assert detail["events"][-1]["event"] == "abandoned"
        assert [r["x_mm"] for r in detail["track"]] == [-12.0, -8.0]
        assert kept["metrics"]["path_length_mm"] == pytest.approx(4.0)


def test_serve_refuses_a_bad_course_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[[step]]\ncase = "tiny"\ntarget = "t1"\nmode = "open"\n')
    cmd = [sys.executable, "-m", "husp.cli", "serve", "--probe", "none", "--port", "0"]
    got = subprocess.run(
        [*cmd, "--cases", str(tmp_path), "--course", str(bad)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert got.returncode == 2
    assert "husp serve: --course: bad.toml: step[0]: mode: 'open' is not one of" in got.stderr
    got = subprocess.run(
        [*cmd, "--cases", str(tmp_path), "--course", str(tmp_path / "none.toml")],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert got.returncode == 2 and "none.toml: cannot read" in got.stderr
