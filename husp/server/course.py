"""A course served to the app (`husp serve --course FILE`, docs/assessment.md §7–8): the
exercise panel follows its steps in order, a step is started only once unlocked (the one
before it mastered), an attempt at a step is judged against the step's standard, and
`GET /api/course?trainee=` tells the page where the trainee stands on each step."""

from __future__ import annotations

from aiohttp import web

from husp.assess.course import Course, Step
from husp.server import shapes
from husp.server.middleware import json_response


class CourseMessageError(ValueError):
    """A start the course does not allow: the message says why (page.py maps it)."""


def progress(course: Course, history, trainee: str | None) -> list[dict]:
    """Course.progress for the trainee's attempts (none when no trainee is named)."""
    return course.progress(history.attempts(trainee=trainee) if trainee else [])


def step_to_start(
    course: Course | None, history, page_case: str, msg: dict, trainee: str
) -> tuple[int, Step] | None:
    """The course step an `exercise_start` asks for, checked: it exists, is on the page's
    case and is unlocked for this trainee. None when no course is served (a free start).
    Runs in a worker thread (it reads the history)."""
    index = msg.get("step")
    if course is None:
        if index is not None:
            raise CourseMessageError("no course is served: start husp serve with --course FILE")
        return None
    n = len(course.steps)
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < n:
        raise CourseMessageError(f"this app follows a course: 'step' must be 0–{n - 1}")
    step = course.steps[index]
    if step.case != page_case:
        raise CourseMessageError(f"step {index + 1} is on case {step.case!r}: open it first")
    if not progress(course, history, trainee)[index]["unlocked"]:
        raise CourseMessageError(
            f"step {index + 1} is locked: master step {index} first (passed twice in a row)"
        )
    return index, step


def step_passed(hub, index: int | None, attempt) -> bool | None:
    """The attempt judged against its step's standard (None: not at a course step)."""
    if index is None or hub.course is None:
        return None
    std = hub.course.steps[index].standard
    return std.passes(
        {"passed": attempt.passed, "score": attempt.score, "metrics": attempt.metrics}
    )


async def api_course(request: web.Request) -> web.Response:
    from husp.server.exercise import _answer, _hub

    hub = _hub(request)
    if hub.course is None:
        return json_response(shapes.course(None, []))
    trainee = request.query.get("trainee") or None
    rows = await _answer(request, lambda h: progress(hub.course, h, trainee))
    return json_response(shapes.course(hub.course, rows))
