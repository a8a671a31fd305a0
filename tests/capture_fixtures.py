"""Helpers of the capture tests: a bundled case to film, the synthetic scanner's videos,
running `husp capture`, and the true pose of a captured frame."""

import contextlib
import io
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from husp import REPO_ROOT
from husp.cases import load_case
from husp.cases.geometry import frame_probe_poses
from husp.cli import main

FPS = 30.0
CASE_ID = "wrist-carpal-tunnel"


def bundled_case(tmp_dir: Path):
    """The bundled wrist case: from cache/cases when built there (`make demo` builds it),
    else built now, coarse, with the real builder."""
    cached = REPO_ROOT / "cache" / "cases" / CASE_ID
    if (cached / "case.json").is_file():
        return load_case(cached)
    from husp.phantom import build, library

    spec = next(c for c in library.CASES if c.id == CASE_ID)
    build.build_region(spec.region, [spec], tmp_dir, 0.5, "capture-test")
    return load_case(tmp_dir / CASE_ID)


def capture_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "husp.cli", "capture", *args]


@dataclass
class Ran:
    returncode: int
    stderr: str


def run_capture(*args: str) -> Ran:
    """`husp capture ARGS` run in this process (the command's own entry point, its stderr
    collected): a subprocess would spend seconds importing on a loaded machine."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["capture", *args])
    return Ran(code, err.getvalue())


def tagged_poses(case) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3), rotations (N, 3, 3)) each captured frame is tagged with, in the
    capture's recording frame (the pose source's own frame)."""
    f = case.frames
    return frame_probe_poses(f.image_to_recording, f.width)
