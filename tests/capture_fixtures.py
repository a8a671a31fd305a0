"""Helpers of the capture tests: a bundled case to film, the synthetic scanner's videos,
running `husp capture` as a subprocess, and the true pose of a captured frame."""

import subprocess
import sys
from pathlib import Path

import numpy as np

from husp import REPO_ROOT
from husp.cases import load_case
from husp.cases.geometry import frame_probe_poses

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


def run_capture(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        capture_cmd(*args), capture_output=True, text=True, timeout=timeout, cwd=REPO_ROOT
    )


def tagged_poses(case) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3), rotations (N, 3, 3)) each captured frame is tagged with, in the
    capture's recording frame (the pose source's own frame)."""
    f = case.frames
    return frame_probe_poses(f.image_to_recording, f.width)
