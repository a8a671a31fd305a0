"""A pose track: the poses of one attempt as the recorder keeps them (t_s, x_mm, y_mm,
roll_deg, pitch_deg, yaw_deg) with the target's state at each pose (docs/assessment.md §1)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

POSE_FIELDS = ("x_mm", "y_mm", "roll_deg", "pitch_deg", "yaw_deg")
TARGET_STATES = ("at", "close", "far")


class TrackError(ValueError):
    """A pose track that cannot be measured: the message says which row and field."""


@dataclass(frozen=True)
class PoseTrack:
    """Arrays of equal length N >= 1, times strictly increasing.

    `state` holds the engine's target state (at/close/far) at each pose, `in_view` whether
    every required structure was in the image; both are optional (None: not known)."""

    t: np.ndarray
    x_mm: np.ndarray
    y_mm: np.ndarray
    roll_deg: np.ndarray
    pitch_deg: np.ndarray
    yaw_deg: np.ndarray
    state: tuple[str, ...] | None = None
    in_view: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        if n == 0:
            raise TrackError("the track has no poses")
        for name in ("t",) + POSE_FIELDS:
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (n,):
                raise TrackError(f"{name}: {a.shape[0] if a.ndim else 0} values for {n} times")
            if not np.all(np.isfinite(a)):
                raise TrackError(f"{name}: row {int(np.argmin(np.isfinite(a)))} is not finite")
            object.__setattr__(self, name, a)
        bad = np.flatnonzero(np.diff(self.t) <= 0)
        if bad.size:
            raise TrackError(f"t: row {int(bad[0]) + 1} does not come after the one before")
        if self.state is not None:
            if len(self.state) != n:
                raise TrackError(f"state: {len(self.state)} values for {n} times")
            for i, s in enumerate(self.state):
                if s not in TARGET_STATES:
                    raise TrackError(f"state: row {i}: {s!r} is not one of {TARGET_STATES}")
            object.__setattr__(self, "state", tuple(self.state))
        if self.in_view is not None:
            v = np.asarray(self.in_view)
            if v.shape != (n,) or v.dtype != bool:
                raise TrackError(f"in_view: must be {n} booleans")
            object.__setattr__(self, "in_view", v)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])

    def positions(self) -> np.ndarray:
        """(N, 2) pad contact points, mm."""
        return np.column_stack([self.x_mm, self.y_mm])

    def euler_deg(self) -> np.ndarray:
        """(N, 3) roll, pitch, yaw, degrees."""
        return np.column_stack([self.roll_deg, self.pitch_deg, self.yaw_deg])

    def until(self, t_end: float) -> PoseTrack:
        """The poses up to and including time t_end (the moment an exam attempt is judged)."""
        keep = self.t <= t_end
        if not keep.any():
            keep[0] = True
        return PoseTrack(
            *(getattr(self, f)[keep] for f in ("t",) + POSE_FIELDS),
            state=None if self.state is None else tuple(np.asarray(self.state)[keep]),
            in_view=None if self.in_view is None else self.in_view[keep],
        )

    @classmethod
    def from_rows(cls, rows: list[dict]) -> PoseTrack:
        """From the recorder's rows ({t_s, x_mm, ..., and optionally state, in_view}).
        Rows whose time does not advance are dropped (the recorder's clock can stand still
        between two poses of one source tick); anything else that is not a number is an
        error naming the row."""
        cols: dict[str, list] = {k: [] for k in ("t_s",) + POSE_FIELDS}
        states: list[str] = []
        views: list[bool] = []
        has_state = bool(rows) and all("state" in r for r in rows)
        has_view = bool(rows) and all("in_view" in r for r in rows)
        last = -math.inf
        for i, row in enumerate(rows):
            if not isinstance(row, dict):
                raise TrackError(f"row {i}: not an object")
            vals = {}
            for k in cols:
                v = row.get(k)
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise TrackError(f"row {i}: {k}: {v!r} is not a finite number")
                vals[k] = float(v)
            if vals["t_s"] <= last:
                continue
            last = vals["t_s"]
            for k, v in vals.items():
                cols[k].append(v)
            if has_state:
                states.append(row["state"])
            if has_view:
                views.append(bool(row["in_view"]))
        return cls(
            np.array(cols["t_s"]),
            *(np.array(cols[k]) for k in POSE_FIELDS),
            state=tuple(states) if has_state else None,
            in_view=np.array(views, dtype=bool) if has_view else None,
        )
