"""Seeded synthetic attempts (docs/assessment.md §2, `husp assess discriminate --synthetic`):
a smooth minimum-jerk reach (an expert's) and a searching, overshooting one (a novice's),
both ending on the target."""

from __future__ import annotations

import numpy as np

from husp.assess.track import PoseTrack
from husp.cases.geometry import ProbePose

RATE_HZ = 100.0


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ from 0 to 1 (Flash & Hogan 1985)."""
    tau = np.clip(tau, 0.0, 1.0)
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5


def reach(start, end, duration_s: float, rate_hz: float = RATE_HZ) -> PoseTrack:
    """A minimum-jerk reach from pose `start` to `end` (each (x, y, roll, pitch, yaw)), all
    five coordinates on the same profile."""
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    s = min_jerk(t / duration_s)[:, None]
    p = np.asarray(start, float) + s * (np.asarray(end, float) - np.asarray(start, float))
    return PoseTrack(t, *p.T)


def with_states(track: PoseTrack, target: ProbePose, tol_mm: float, tol_deg: float) -> PoseTrack:
    """The track with the engine's rule for the target state (every structure in view)."""
    from husp.assess.metrics import pose_error

    states = []
    for i in range(len(track)):
        d, a = pose_error(track, i, target)
        states.append(
            "at"
            if d <= tol_mm and a <= tol_deg
            else "close"
            if d <= 3 * tol_mm and a <= 3 * tol_deg
            else "far"
        )
    view = np.array([s != "far" for s in states])
    return PoseTrack(
        track.t,
        track.x_mm,
        track.y_mm,
        track.roll_deg,
        track.pitch_deg,
        track.yaw_deg,
        state=tuple(states),
        in_view=view,
    )


def concat(*tracks: PoseTrack) -> PoseTrack:
    """Tracks one after the other on one clock (each next one starts 1/RATE_HZ later)."""
    cols = {k: [] for k in ("t", "x_mm", "y_mm", "roll_deg", "pitch_deg", "yaw_deg")}
    offset = 0.0
    for i, tr in enumerate(tracks):
        sl = slice(None) if i == 0 else slice(1, None)  # the shared joint pose once
        cols["t"].append(tr.t[sl] - tr.t[0] + offset)
        for k in list(cols)[1:]:
            cols[k].append(getattr(tr, k)[sl])
        offset = cols["t"][-1][-1]
    return PoseTrack(*(np.concatenate(v) for v in cols.values()))


TARGET = ProbePose(x_mm=40.0, y_mm=10.0, roll_deg=0.0, pitch_deg=10.0, yaw_deg=30.0)
START = (0.0, 0.0, 0.0, 0.0, 0.0)
END = (TARGET.x_mm, TARGET.y_mm, TARGET.roll_deg, TARGET.pitch_deg, TARGET.yaw_deg)
TOL_MM, TOL_DEG = 4.0, 6.0
HOLD_S = 1.0


def expert_attempt(rng: np.random.Generator) -> PoseTrack:
    """One smooth reach (1.5–2.5 s) onto the target, then a held still pose."""
    end = np.array(END) + rng.normal(0, [0.8, 0.8, 0.5, 0.5, 0.5])
    move = reach(START, end, rng.uniform(1.5, 2.5))
    hold = reach(end, end, HOLD_S + 0.5)
    return with_states(concat(move, hold), TARGET, TOL_MM, TOL_DEG)


def novice_attempt(rng: np.random.Generator) -> PoseTrack:
    """A search: 3–5 sub-movements to wrong places (overshooting past the target, off to
    the sides, wrong tilts), each a minimum-jerk stroke, then the reach back and a hold."""
    legs = []
    here = np.array(START, float)
    for _ in range(rng.integers(3, 6)):
        overshoot = np.array(END) + rng.normal(0, [18, 14, 8, 10, 25])
        legs.append(reach(here, overshoot, rng.uniform(0.6, 1.4)))
        here = overshoot
    end = np.array(END) + rng.normal(0, [0.8, 0.8, 0.5, 0.5, 0.5])
    legs.append(reach(here, end, rng.uniform(0.8, 1.4)))
    legs.append(reach(end, end, HOLD_S + 0.5))
    return with_states(concat(*legs), TARGET, TOL_MM, TOL_DEG)


def populations(n: int = 20, seed: int = 10) -> tuple[list[PoseTrack], list[PoseTrack]]:
    """(experts, novices): n seeded attempts each."""
    rng = np.random.default_rng(seed)
    return [expert_attempt(rng) for _ in range(n)], [novice_attempt(rng) for _ in range(n)]
