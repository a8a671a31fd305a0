"""The pose stream as a function of host time: the pose at any instant between two samples
(position linear, orientation by slerp), and None where there is no pose to give — before
the first sample, after the last, or across a gap (two samples further apart than
MAX_GAP_S: the probe went away, or sent nothing)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from husp.capture.poses import PoseSample

MAX_GAP_S = 0.25


class PoseTrack:
    def __init__(self, samples: list[PoseSample], max_gap_s: float = MAX_GAP_S) -> None:
        samples = sorted(samples, key=lambda s: s.t_host_s)
        t = np.array([s.t_host_s for s in samples])
        keep = np.concatenate([[True], np.diff(t) > 1e-9]) if len(t) else np.zeros(0, bool)
        self.times = t[keep]
        self.matrices = (
            np.stack([s.probe_to_recording for s in samples])[keep]
            if len(samples)
            else np.zeros((0, 4, 4))
        )
        self.max_gap_s = max_gap_s
        self._slerp = (
            Slerp(self.times, Rotation.from_matrix(self.matrices[:, :3, :3]))
            if len(self.times) >= 2
            else None
        )

    def __len__(self) -> int:
        return len(self.times)

    @property
    def rotations(self) -> np.ndarray:
        return self.matrices[:, :3, :3]

    def gaps(self) -> list[tuple[float, float]]:
        """(start, end) host times of the gaps inside the stream."""
        d = np.diff(self.times)
        return [
            (float(self.times[i]), float(self.times[i + 1]))
            for i in np.where(d > self.max_gap_s)[0]
        ]

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(matrices (N, 4, 4), valid (N,)) at host times t; invalid ones are identity."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.tile(np.eye(4), (len(t), 1, 1))
        if self._slerp is None:
            return out, np.zeros(len(t), bool)
        inside = (t >= self.times[0]) & (t <= self.times[-1])
        j = np.clip(np.searchsorted(self.times, t), 1, len(self.times) - 1)
        span = self.times[j] - self.times[j - 1]
        valid = inside & (span <= self.max_gap_s)
        if valid.any():
            tv = t[valid]
            jv = j[valid]
            u = ((tv - self.times[jv - 1]) / span[valid])[:, None]
            pos = (1 - u) * self.matrices[jv - 1, :3, 3] + u * self.matrices[jv, :3, 3]
            m = out[valid]
            m[:, :3, :3] = self._slerp(tv).as_matrix()
            m[:, :3, 3] = pos
            out[valid] = m
        return out, valid
