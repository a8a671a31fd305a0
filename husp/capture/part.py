"""The part folder: a capture written as it happens, so that nothing recorded is lost when
the capture is stopped (Ctrl+C), crashes, or loses a source. `CASE_DIR.part/` holds

- `meta.json`: the sources, the screen region, the spacing, the frame size;
- `frames.u8`: the cropped grey frames, H·W bytes each, appended;
- `frames.jsonl`: one line per frame: host time `t` (s, monotonic), the source's frame
  number `n`;
- `poses.jsonl`: one line per pose: host time `t`, `m` the 16 numbers (row-major) of
  T_R<-b, the probe in the recording frame, and for a probe `tp` its own clock (s);
- `events.jsonl`: what happened: a source lost or back, the stop and why.

Every file is append-only; a reader takes the whole lines and whole frames there are, so a
capture cut at any moment is read back up to its last complete frame. `husp capture
--finish CASE_DIR.part --out CASE_DIR` makes the case from it (again, with `--lag-ms`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from husp.capture.poses import PoseSample

PART_SUFFIX = ".part"


class PartError(Exception):
    pass


def part_dir_for(out_dir: Path) -> Path:
    return out_dir.with_name(out_dir.name + PART_SUFFIX)


class PartWriter:
    def __init__(self, folder: Path, meta: dict) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and any(self.folder.iterdir()):
            raise PartError(
                f"{self.folder} holds an earlier capture: make its case with "
                f"`husp capture --finish {self.folder} --out CASE_DIR`, or remove it"
            )
        self.folder.mkdir(parents=True, exist_ok=True)
        self.meta = dict(meta)
        self._write_meta()
        self._frames = open(self.folder / "frames.u8", "ab")  # noqa: SIM115 - kept open
        self._frame_lines = open(self.folder / "frames.jsonl", "a", encoding="utf-8")  # noqa: SIM115
        self._pose_lines = open(self.folder / "poses.jsonl", "a", encoding="utf-8")  # noqa: SIM115
        self._events = open(self.folder / "events.jsonl", "a", encoding="utf-8")  # noqa: SIM115
        self.frames = 0
        self.poses = 0

    def _write_meta(self) -> None:
        tmp = self.folder / "meta.json.tmp"
        tmp.write_text(json.dumps(self.meta, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, self.folder / "meta.json")

    def update_meta(self, **fields) -> None:
        self.meta.update(fields)
        self._write_meta()

    def frame(self, pixels: np.ndarray, t_host_s: float, n: int) -> None:
        self._frames.write(np.ascontiguousarray(pixels, dtype=np.uint8).tobytes())
        self._frame_lines.write(json.dumps({"t": round(t_host_s, 6), "n": int(n)}) + "\n")
        self.frames += 1

    def pose(self, s: PoseSample) -> None:
        m = [round(float(v), 6) for v in np.asarray(s.probe_to_recording).ravel()]
        row = {"t": round(s.t_host_s, 6), "m": m}
        if s.t_probe_s is not None:
            row["tp"] = round(s.t_probe_s, 6)
        self._pose_lines.write(json.dumps(row) + "\n")
        self.poses += 1

    def event(self, t_host_s: float, what: str, detail: str = "") -> None:
        self._events.write(
            json.dumps({"t": round(t_host_s, 6), "what": what, "detail": detail}) + "\n"
        )
        self._events.flush()

    def flush(self) -> None:
        # frames before their lines: a line never names a frame that is not on disk
        for f in (self._frames, self._frame_lines, self._pose_lines, self._events):
            f.flush()

    def close(self) -> None:
        self.flush()
        for f in (self._frames, self._frame_lines, self._pose_lines, self._events):
            f.close()


@dataclass
class PartData:
    folder: Path
    meta: dict
    pixels: np.ndarray  # (N, H, W) uint8 (memory-mapped)
    stamps_s: np.ndarray  # (N,)
    source_index: np.ndarray  # (N,)
    poses: list[PoseSample]
    events: list[dict]


def _lines(path: Path) -> list[dict]:
    """The whole JSON lines of a file (a last line cut short is left out)."""
    if not path.exists():
        return []
    out = []
    with open(path, encoding="utf-8", errors="replace") as f:
        for n, line in enumerate(f, 1):
            if not line.endswith("\n"):
                break  # cut short: the capture stopped while writing it
            try:
                out.append(json.loads(line))
            except ValueError as e:
                raise PartError(f"{path}:{n}: not a capture line ({e})") from None
    return out


def read_part(folder: Path) -> PartData:
    folder = Path(folder)
    try:
        meta = json.loads((folder / "meta.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise PartError(f"{folder}: not a capture part folder ({e})") from None
    shape = meta.get("frame_shape")
    lines = _lines(folder / "frames.jsonl")
    if shape is None or not lines:
        pixels = np.zeros((0, 1, 1), np.uint8)
        lines = []
    else:
        h, w = (int(v) for v in shape)
        size = (folder / "frames.u8").stat().st_size
        n = min(len(lines), size // (h * w))
        lines = lines[:n]
        pixels = (
            np.memmap(folder / "frames.u8", np.uint8, "r", shape=(n, h, w))
            if n
            else np.zeros((0, h, w), np.uint8)
        )
    poses = []
    for row in _lines(folder / "poses.jsonl"):
        m = np.asarray(row["m"], float).reshape(4, 4)
        poses.append(PoseSample(float(row["t"]), m, row.get("tp")))
    return PartData(
        folder,
        meta,
        pixels,
        np.array([float(r["t"]) for r in lines]),
        np.array([int(r["n"]) for r in lines], dtype=np.int64),
        poses,
        _lines(folder / "events.jsonl"),
    )
