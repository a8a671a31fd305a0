"""Typed access to untrusted JSON: strict parsing and getters that raise CaseError naming
the file and the field path ("case.json: pad.x_range_mm: must be [min, max] ...")."""

from __future__ import annotations

import json
import math

import numpy as np

from husp.cases.errors import CaseError
from husp.cases.geometry import ProbePose


def finite(v: int | float) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an integer too large for a float
        return False


class Fields:
    """Typed access to a JSON object that raises CaseError naming the field path."""

    def __init__(self, file: str, obj, path: str = ""):
        self.file, self.obj, self.path = file, obj, path
        if not isinstance(obj, dict):
            raise CaseError(file, path or "(top level)", "must be an object")

    def _name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.obj and self.obj[key] is not None

    def err(self, key: str, message: str) -> CaseError:
        return CaseError(self.file, self._name(key), message)

    def get(self, key: str, required: bool = True, default=None):
        if key not in self.obj or self.obj[key] is None:
            if required:
                raise self.err(key, "is required")
            return default
        return self.obj[key]

    def str(self, key: str, required: bool = True, default: str = "") -> str:
        v = self.get(key, required, default)
        if not isinstance(v, str):
            raise self.err(key, "must be a string")
        if not is_text(v):
            raise self.err(key, "must be text (a \\u escape of a lone surrogate is not)")
        if required and not v.strip():
            raise self.err(key, "must not be empty")
        return v

    def num(self, key: str, required: bool = True, default: float = 0.0, positive=False):
        v = self.get(key, required, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not finite(v):
            raise self.err(key, "must be a finite number")
        if positive and v <= 0:
            raise self.err(key, "must be > 0")
        return float(v)

    def obj_(self, key: str, required: bool = True) -> Fields | None:
        v = self.get(key, required)
        return None if v is None else Fields(self.file, v, self._name(key))

    def list(self, key: str, required: bool = True) -> list:
        v = self.get(key, required, [])
        if not isinstance(v, list):
            raise self.err(key, "must be a list")
        return v

    def child(self, key: str, index: int) -> Fields:
        return Fields(self.file, self.obj[key][index], f"{self._name(key)}[{index}]")


def is_text(v: str) -> bool:
    try:
        v.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def numbers(v) -> np.ndarray | None:
    """A JSON list (of lists) of numbers as a float array, or None when it is not one
    (strings, booleans, ragged lists, integers too large for a float are not)."""
    try:
        a = np.asarray(v)
    except (ValueError, TypeError, OverflowError, RecursionError):
        return None
    if a.dtype.kind not in "iuf":
        return None
    return a.astype(float)


def matrix4(f: Fields, key: str) -> np.ndarray:
    v = f.get(key)
    m = numbers(v)
    if m is None:
        raise f.err(key, "must be a 4x4 matrix of numbers (list of 4 rows)")
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise f.err(key, "must be a 4x4 matrix of finite numbers (list of 4 rows)")
    if not np.allclose(m[3], [0, 0, 0, 1]):
        raise f.err(key, "last row must be [0, 0, 0, 1]")
    r = m[:3, :3]
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-4) or np.linalg.det(r) < 0:
        raise f.err(key, "must be rigid (rotation part orthonormal, det +1)")
    return m


def span(f: Fields, key: str) -> tuple[float, float]:
    v = f.get(key)
    if (
        not isinstance(v, list)
        or len(v) != 2
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        or not all(finite(x) for x in v)
        or not v[0] < v[1]
    ):
        raise f.err(key, "must be [min, max] with min < max (mm)")
    return float(v[0]), float(v[1])


def probe_pose(f: Fields) -> ProbePose:
    return ProbePose(
        x_mm=f.num("x_mm"),
        y_mm=f.num("y_mm"),
        roll_deg=f.num("roll_deg", required=False),
        pitch_deg=f.num("pitch_deg", required=False),
        yaw_deg=f.num("yaw_deg", required=False),
    )


def parse_json(text: bytes, file: str):
    """Strict JSON: UTF-8, no NaN/Infinity, no number too large for a float, bounded nesting."""

    def constant(name):
        raise ValueError(f"{name} is not allowed")

    def number(s):
        v = float(s)
        if not math.isfinite(v):
            raise ValueError(f"number {s[:20]} is too large")
        return v

    try:
        return json.loads(text.decode("utf-8"), parse_constant=constant, parse_float=number)
    except RecursionError:
        raise CaseError(file, None, "not valid JSON: nested too deeply") from None
    except ValueError as e:  # JSONDecodeError, UnicodeDecodeError, too many int digits
        raise CaseError(file, None, f"not valid JSON: {e}") from None
