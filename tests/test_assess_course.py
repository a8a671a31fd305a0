"""Course files and mastery (husp/assess/course.py, `husp assess course`)."""

import pytest

from husp.assess.course import CourseError, load_course
from husp.assess.db import Attempt, History
from husp.cli import main

COURSE = """
title = "Wrist basics"
[[step]]
case = "wrist"
target = "nerve"
exercise = "find_view"
mode = "practice"
[[step]]
case = "wrist"
target = "nerve"
mode = "exam"
standard = { metric = "path_length_mm", cut = 60.0 }
[[step]]
case = "wrist"
target = "nerve"
exercise = "identify"
"""

ROW = {"t_s": 0, "x_mm": 0, "y_mm": 0, "roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0}


def attempt(mode, passed, path=30.0, exercise="find_view"):
    return Attempt(
        "ana",
        "wrist",
        "nerve",
        exercise,
        mode,
        [ROW],
        {"path_length_mm": path},
        passed=passed,
        score=80.0,
    )


def progress(tmp_path, attempts):
    (tmp_path / "c.toml").write_text(COURSE)
    db = tmp_path / f"h{len(list(tmp_path.iterdir()))}.sqlite"
    with History(db) as h:
        for a in attempts:
            h.add_attempt(a)
        return load_course(tmp_path / "c.toml").progress(h.attempts(trainee="ana")), db


def test_a_step_unlocks_once_the_one_before_is_passed_twice_in_a_row(tmp_path):
    p, _ = progress(tmp_path, [])
    assert [(x["unlocked"], x["mastered"]) for x in p] == [
        (True, False),
        (False, False),
        (False, False),
    ]  # noqa: E501
    # passed, failed, passed: not two in a row
    p, _ = progress(
        tmp_path, [attempt("practice", True), attempt("practice", False), attempt("practice", True)]
    )  # noqa: E501
    assert not p[0]["mastered"] and not p[1]["unlocked"]
    # ... then passed again: mastered, the exam opens; its standard also wants a short path
    p, db = progress(
        tmp_path,
        [
            attempt("practice", True),
            attempt("practice", True),
            attempt("exam", True, path=90.0),
            attempt("exam", True),
        ],
    )
    assert p[0]["mastered"] and p[1]["unlocked"] and p[1]["passed"] == 1
    assert not p[1]["mastered"] and not p[2]["unlocked"]
    main(["assess", "course", str(tmp_path / "c.toml"), "--trainee", "ana", "--db", str(db)])


def test_course_cli_prints_each_step(tmp_path, capsys):
    _, db = progress(tmp_path, [attempt("practice", True), attempt("practice", True)])
    assert (
        main(["assess", "course", str(tmp_path / "c.toml"), "--trainee", "ana", "--db", str(db)])
        == 0
    )  # noqa: E501
    out = capsys.readouterr().out.splitlines()
    assert out[1] == "1. wrist / nerve: find_view (practice) — mastered, 2 of 2 attempts passed"
    assert out[2].endswith("— open, 0 of 0 attempts passed") and "locked" in out[3]


@pytest.mark.parametrize(
    "text,why",
    [
        ("title = 1\n[[step]]\ncase='a'\ntarget='b'", "title: must be text"),
        ("title = 'x'", "step: a course lists at least one"),
        ("[[step]]\ncase='a'", r"step\[0\]: target: must be an id"),
        ("[[step]]\ncase='a'\ntarget='b'\nmode='open'", "mode: 'open' is not one of"),
        (
            "[[step]]\ncase='a'\ntarget='b'\nstandard={metric='speed', cut=1}",
            "unknown metric 'speed'",
        ),  # noqa: E501
        ("[[step]]\ncase='a'\ntarget='b'\nstandard={metric='score'}", "needs a finite cut"),
        ("[[step", "not TOML"),
    ],
)
def test_bad_course_files_say_where(tmp_path, text, why):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(CourseError, match=why):
        load_course(p)
    assert (
        main(["assess", "course", str(p), "--trainee", "ana", "--db", str(tmp_path / "h.sqlite")])
        == 1
    )  # noqa: E501
