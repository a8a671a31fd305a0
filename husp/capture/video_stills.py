"""A folder of stills with a timestamp table as a video source.

The folder holds PNG (or DICOM) images and `timestamps.csv` with a header row and the
columns `image` (file name, relative to the folder) and `timestamp_s` (seconds, any
origin, increasing): the stills are played live at those times on the host clock. The
images are read with the stills importer's readers (husp.cases.importers.stills)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from husp.capture.video import PacedPlayer, VideoError, VideoSource
from husp.cases.errors import CaseError

TABLE = "timestamps.csv"


class StillsSource(VideoSource):
    kind = "stills"

    def __init__(self, folder: Path, live: bool = True) -> None:
        super().__init__(str(folder))
        self.live = live
        table = folder / TABLE
        try:
            with open(table, newline="", encoding="utf-8") as f:
                rows = list(csv.DictReader(f))
        except FileNotFoundError:
            raise VideoError(
                f"{folder}: a folder of stills needs {TABLE} (columns image, timestamp_s)"
            ) from None
        except (OSError, UnicodeDecodeError, csv.Error) as e:
            raise VideoError(f"{table}: cannot read it ({e})") from e
        if not rows or not {"image", "timestamp_s"} <= set(rows[0]):
            raise VideoError(f"{table}: needs a header with image,timestamp_s and rows")
        self.paths: list[Path] = []
        times = []
        for n, row in enumerate(rows, 2):
            p = folder / (row["image"] or "").strip()
            if not p.is_file():
                raise VideoError(f"{table}:{n}: image {row['image']!r} not found")
            try:
                t = float(row["timestamp_s"])
            except (TypeError, ValueError):
                raise VideoError(f"{table}:{n}: timestamp_s {row['timestamp_s']!r}") from None
            if not np.isfinite(t) or (times and t <= times[-1]):
                raise VideoError(f"{table}:{n}: timestamp_s must be finite and increasing")
            self.paths.append(p)
            times.append(t)
        self.times_s = np.asarray(times) - times[0]
        if len(times) > 1:
            self.frame_period_s = float(np.median(np.diff(self.times_s)))

    def _read(self, path: Path) -> np.ndarray:
        from husp.cases.importers.stills import _read_dicom, _read_png

        try:
            return _read_png(path) if path.suffix.lower() == ".png" else _read_dicom(path, 0)[0]
        except CaseError as e:
            raise VideoError(str(e)) from e

    def _run(self) -> None:
        player = PacedPlayer(self)
        for i, (p, t) in enumerate(zip(self.paths, self.times_s, strict=True)):
            img = self._read(p)  # before the wait: reading is part of the source's delay
            if not player.due(float(t)):
                if self._stop.is_set():
                    return
                continue
            self._deliver(img, i, player.stamp(float(t)))
