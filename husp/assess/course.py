"""A course: cases and exercises in order, each with a pass standard; a step unlocks when
the one before it is mastered — passed on MASTERY_RUN attempts in a row (docs/assessment.md
§7). The file is TOML (stdlib tomllib)."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from husp.assess.db import EXERCISES, MODES

MASTERY_RUN = 2


class CourseError(ValueError):
    """A course file that cannot be used: `file: field: message`."""


@dataclass(frozen=True)
class Standard:
    """Passing an attempt: the exercise's own verdict (`passed`) and, when `metric` is set,
    that metric on the right side of `cut` (set by the author, or by `husp assess standard`)."""

    metric: str | None = None
    cut: float | None = None
    lower_is_better: bool = True

    def passes(self, attempt: dict) -> bool:
        if not attempt.get("passed"):
            return False
        if self.metric is None:
            return True
        v = attempt["score"] if self.metric == "score" else attempt["metrics"].get(self.metric)
        if v is None:
            return False
        return v <= self.cut if self.lower_is_better else v >= self.cut

    def describe(self) -> str:
        """The standard in words, as the app and the CLI show it."""
        if self.metric is None:
            return "the exercise's own verdict"
        side = "≤" if self.lower_is_better else "≥"
        return f"passed and {self.metric} {side} {self.cut:g}"


@dataclass(frozen=True)
class Step:
    case: str
    target: str
    exercise: str
    mode: str
    standard: Standard

    def attempts_of(self, attempts: list[dict]) -> list[dict]:
        return [
            a
            for a in attempts
            if (a["case"], a["target"], a["exercise"], a["mode"])
            == (self.case, self.target, self.exercise, self.mode)
        ]


@dataclass(frozen=True)
class Course:
    title: str
    steps: tuple[Step, ...]

    def progress(self, attempts: list[dict]) -> list[dict]:
        """Per step for one trainee's attempts (oldest first): attempts, passed, mastered,
        unlocked, and each attempt's (id, verdict under the step's standard)."""
        out = []
        unlocked = True
        for step in self.steps:
            mine = step.attempts_of(attempts)
            verdicts = [step.standard.passes(a) for a in mine]
            mastered = len(verdicts) >= MASTERY_RUN and all(verdicts[-MASTERY_RUN:])
            ids = [a.get("id") for a in mine]
            out.append({"step": step, "attempts": len(mine), "passed": sum(verdicts),
                        "mastered": mastered, "unlocked": unlocked,
                        "verdicts": list(zip(ids, verdicts, strict=True))})  # fmt: skip
            unlocked = unlocked and mastered
        return out


def load_course(path: Path) -> Course:
    from husp.assess.metrics import METRIC_INFO

    path = Path(path)
    name = path.name
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise CourseError(f"{name}: cannot read: {e.strerror or e}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise CourseError(f"{name}: not TOML: {e}") from None
    title = data.get("title", name)
    if not isinstance(title, str):
        raise CourseError(f"{name}: title: must be text")
    raw = data.get("step")
    if not isinstance(raw, list) or not raw:
        raise CourseError(f"{name}: step: a course lists at least one [[step]]")
    steps = []
    for i, s in enumerate(raw):
        where = f"{name}: step[{i}]"
        if not isinstance(s, dict):
            raise CourseError(f"{where}: must be a table")
        for k in ("case", "target"):
            if not isinstance(s.get(k), str) or not s[k]:
                raise CourseError(f"{where}: {k}: must be an id")
        exercise = s.get("exercise", "find_view")
        mode = s.get("mode", "practice")
        if exercise not in EXERCISES:
            raise CourseError(f"{where}: exercise: {exercise!r} is not one of {EXERCISES}")
        if mode not in MODES:
            raise CourseError(f"{where}: mode: {mode!r} is not one of {MODES}")
        st = s.get("standard", {})
        if not isinstance(st, dict):
            raise CourseError(f"{where}: standard: must be a table")
        metric = st.get("metric")
        if metric is not None and metric != "score" and metric not in METRIC_INFO:
            raise CourseError(f"{where}: standard.metric: unknown metric {metric!r}")
        cut = st.get("cut")
        if metric is not None and (
            isinstance(cut, bool) or not isinstance(cut, int | float) or not math.isfinite(cut)
        ):
            raise CourseError(f"{where}: standard.cut: a metric needs a finite cut")
        lower = st.get("lower_is_better", True)
        if not isinstance(lower, bool):
            raise CourseError(f"{where}: standard.lower_is_better: must be true or false")
        std = Standard(metric, None if cut is None else float(cut), lower)
        steps.append(Step(s["case"], s["target"], exercise, mode, std))
    return Course(title, tuple(steps))
