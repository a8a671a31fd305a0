"""The metrics of one attempt, computed from its pose track. Every formula is written out in
docs/assessment.md §2; the names below are the ones stored, exported and plotted.

Derivatives (acceleration, jerk) are taken on the track resampled onto a uniform grid at
GRID_HZ with a Savitzky–Golay filter (scipy.signal.savgol_filter: a local polynomial of
degree 5 over SG_WINDOW_S), which reproduces a polynomial motion of degree <= 5 exactly —
the minimum-jerk reach among them — while a plain third difference would turn the pad's
count steps into noise.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.integrate import simpson
from scipy.signal import savgol_filter
from scipy.spatial import ConvexHull, QhullError

from husp.assess.track import PoseTrack
from husp.cases.geometry import ProbePose
from husp.rotations import dcm_nb, euler_zyx_to_matrix, rotation_angle_deg

GRID_HZ = 100.0
SG_WINDOW_S = 0.25
SG_ORDER = 5
#: the probe's length: its handle end, HANDLE_MM above the contact point along the probe's
#: axis, traces the working volume (a tilt moves it as a slide does)
HANDLE_MM = 100.0
#: a reversal counts when a coordinate goes back by more than this from its last extreme
REVERSAL_MM = 2.0
REVERSAL_DEG = 3.0
#: a contact point that moves less than this between two poses stands still
STILL_MM = 1e-6
#: how long the target must stay green for a "held green" (the exercise may set its own)
DEFAULT_HOLD_S = 2.0

#: name -> (unit, which way is better — "" where the literature does not say —, what it is):
#: for plots, tables and discrimination
METRIC_INFO: dict[str, tuple[str, str, str]] = {
    "duration_s": ("s", "lower", "duration of the attempt"),
    "time_to_green_s": ("s", "lower", "time to the first green"),
    "time_to_held_green_s": ("s", "lower", "time until green had been held for the hold time"),
    "path_length_mm": ("mm", "lower", "pad path length"),
    "angular_path_deg": ("deg", "lower", "angular path"),
    "mean_speed_mm_s": ("mm/s", "", "mean speed on the pad"),
    "mean_angular_speed_deg_s": ("deg/s", "", "mean angular speed"),
    "mean_acceleration_mm_s2": ("mm/s²", "lower", "mean acceleration magnitude"),
    "mean_jerk_mm_s3": ("mm/s³", "lower", "mean jerk magnitude"),
    "dimensionless_jerk": ("", "lower", "dimensionless jerk T⁵/L²·∫|j|²dt"),
    "working_area_mm2": ("mm²", "lower", "convex hull of the contact points"),
    "working_volume_cm3": ("cm³", "lower", "convex hull of the handle end"),
    "reversals": ("", "lower", "corrections: reversals of slide or tilt"),
    "final_distance_mm": ("mm", "lower", "final distance to the target"),
    "final_angle_deg": ("deg", "lower", "final angle to the target"),
    "in_view_fraction": ("", "higher", "fraction of time with the required structures in view"),
    "identification_correct": ("", "higher", "the structure named was found (1) or not (0)"),
    "response_time_s": ("s", "lower", "time from the question to the answer"),
}


@dataclass(frozen=True)
class Identification:
    """One identify question: the structure asked for, the one answered (None: no answer),
    and when each happened (seconds on the track's clock)."""

    asked: str
    answered: str | None
    t_asked: float
    t_answered: float | None


@dataclass(frozen=True)
class Metrics:
    """None where a metric cannot be told (no target, no state, never green, too short)."""

    duration_s: float
    time_to_green_s: float | None
    time_to_held_green_s: float | None
    path_length_mm: float
    angular_path_deg: float
    mean_speed_mm_s: float | None
    mean_angular_speed_deg_s: float | None
    mean_acceleration_mm_s2: float | None
    mean_jerk_mm_s3: float | None
    dimensionless_jerk: float | None
    working_area_mm2: float
    working_volume_cm3: float
    reversals: int
    final_distance_mm: float | None
    final_angle_deg: float | None
    in_view_fraction: float | None
    identification_correct: int | None
    response_time_s: float | None

    def as_dict(self) -> dict:
        return asdict(self)


def compute(
    track: PoseTrack,
    target: ProbePose | None = None,
    hold_s: float = DEFAULT_HOLD_S,
    identification: Identification | None = None,
) -> Metrics:
    """Every metric of the attempt whose poses are `track` (docs/assessment.md §2)."""
    duration = track.duration_s
    path = path_length_mm(track)
    ang = angular_path_deg(track)
    acc, jerk, dlj = smoothness(track)
    final_d = final_a = None
    if target is not None:
        final_d, final_a = pose_error(track, -1, target)
    correct = response = None
    if identification is not None:
        correct = int(identification.answered == identification.asked)
        if identification.t_answered is not None:
            response = identification.t_answered - identification.t_asked
    return Metrics(
        duration_s=duration,
        time_to_green_s=time_to_green_s(track),
        time_to_held_green_s=time_to_held_green_s(track, hold_s),
        path_length_mm=path,
        angular_path_deg=ang,
        mean_speed_mm_s=path / duration if duration > 0 else None,
        mean_angular_speed_deg_s=ang / duration if duration > 0 else None,
        mean_acceleration_mm_s2=acc,
        mean_jerk_mm_s3=jerk,
        dimensionless_jerk=dlj,
        working_area_mm2=working_area_mm2(track),
        working_volume_cm3=working_volume_mm3(track) / 1000.0,
        reversals=reversals(track),
        final_distance_mm=final_d,
        final_angle_deg=final_a,
        in_view_fraction=in_view_fraction(track),
        identification_correct=correct,
        response_time_s=response,
    )


def path_length_mm(track: PoseTrack) -> float:
    """L = Σ |p_{i+1} − p_i| over the contact points p on the pad."""
    return float(np.sum(np.linalg.norm(np.diff(track.positions(), axis=0), axis=1)))


def rotations(track: PoseTrack) -> np.ndarray:
    """(N, 3, 3) the probe's orientation at each pose (pad <- probe)."""
    return np.swapaxes(dcm_nb(np.radians(track.euler_deg())), -1, -2)


def angular_path_deg(track: PoseTrack) -> float:
    """Θ = Σ angle(R_i^T R_{i+1}): the rotation angles between successive orientations, so a
    turn is counted once whichever Euler angles carry it (and yaw wraps freely)."""
    r = rotations(track)
    if len(r) < 2:
        return 0.0
    return float(np.sum(rotation_angle_deg(r[:-1], r[1:])))


def _grid(track: PoseTrack) -> tuple[np.ndarray, np.ndarray] | None:
    """The contact points resampled every 1/GRID_HZ s (linear interpolation), or None when
    the track is too short for the filter."""
    n = int(np.floor(track.duration_s * GRID_HZ + 1e-9)) + 1
    if n < SG_ORDER + 2:
        return None
    t = track.t[0] + np.arange(n) / GRID_HZ
    p = np.column_stack([np.interp(t, track.t, track.x_mm), np.interp(t, track.t, track.y_mm)])
    return t, p


def derivative(p: np.ndarray, order: int) -> np.ndarray:
    """d^order p / dt^order on the uniform grid (Savitzky–Golay, degree SG_ORDER)."""
    window = int(round(SG_WINDOW_S * GRID_HZ)) | 1
    window = min(window, len(p) if len(p) % 2 else len(p) - 1)
    return savgol_filter(
        p, window, SG_ORDER, deriv=order, delta=1.0 / GRID_HZ, axis=0, mode="interp"
    )


def movement(track: PoseTrack) -> PoseTrack:
    """The track without its still lead-in and its still end (the hold on the target):
    from the last pose before the contact point first moves to the first pose after which
    it never moves again. A duration-normalised smoothness must not count the waiting."""
    p = track.positions()
    moves = np.flatnonzero(np.linalg.norm(np.diff(p, axis=0), axis=1) > STILL_MM)
    if moves.size == 0:
        return track.until(track.t[0])
    first, last = int(moves[0]), int(moves[-1]) + 1
    keep = slice(first, last + 1)
    return PoseTrack(
        *(
            getattr(track, f)[keep]
            for f in ("t", "x_mm", "y_mm", "roll_deg", "pitch_deg", "yaw_deg")
        )
    )


def smoothness(track: PoseTrack) -> tuple[float | None, float | None, float | None]:
    """(mean |a|, mean |j|, dimensionless jerk) of the contact point over its movement
    (movement(): the still lead-in and the still hold at the end left out).

    Dimensionless jerk (Flash & Hogan 1985; Hogan & Sternad 2009):
    DJ = T⁵ / L² · ∫ |d³p/dt³|² dt, T the duration, L the path length. It has no unit and
    does not change with the movement's size or pace: a minimum-jerk reach scores 720
    whatever its length and duration; a searching, correcting movement scores far more."""
    track = movement(track)
    g = _grid(track)
    if g is None:
        return None, None, None
    t, p = g
    a = np.linalg.norm(derivative(p, 2), axis=1)
    j = np.linalg.norm(derivative(p, 3), axis=1)
    duration = t[-1] - t[0]
    length = path_length_mm(track)
    dlj = None
    if length > 0:
        dlj = float(duration**5 / length**2 * simpson(j**2, x=t))
    # time averages (1/T ∫ |a| dt), not sample means, which weigh the ends by the grid
    return float(simpson(a, x=t) / duration), float(simpson(j, x=t) / duration), dlj


def _hull_measure(points: np.ndarray) -> float:
    """Area (2D) or volume (3D) of the convex hull; 0 for a degenerate set (a line, a plane)."""
    pts = np.unique(np.round(points, 6), axis=0)
    if len(pts) <= points.shape[1]:
        return 0.0
    try:
        return float(ConvexHull(pts).volume)
    except QhullError:
        return 0.0


def working_area_mm2(track: PoseTrack) -> float:
    """Area of the convex hull of the contact points on the pad."""
    return _hull_measure(track.positions())


def handle_points_mm(track: PoseTrack) -> np.ndarray:
    """(N, 3) the probe's handle end in the pad frame: p − HANDLE_MM · z_b (z_b, the probe's
    axis into the skin, is R's third column)."""
    r = rotations(track)
    contact = np.column_stack([track.x_mm, track.y_mm, np.zeros(len(track))])
    return contact - HANDLE_MM * r[:, :, 2]


def working_volume_mm3(track: PoseTrack) -> float:
    """Volume of the convex hull of the handle end (Le Lous et al. 2020's working volume,
    for a probe whose tip stays on the pad): slides and tilts both widen it."""
    return _hull_measure(handle_points_mm(track))


def count_reversals(s: np.ndarray, threshold: float) -> int:
    """Turns of direction of the signal s that go back more than `threshold` from the last
    extreme (hysteresis, so a tremor smaller than the threshold counts none)."""
    direction, extreme, count = 0, s[0], 0
    for v in s[1:]:
        if direction == 0:
            if abs(v - extreme) >= threshold:
                direction, extreme = (1 if v > extreme else -1), v
        elif (v - extreme) * direction > 0:
            extreme = v
        elif (extreme - v) * direction >= threshold:
            count += 1
            direction, extreme = -direction, v
    return count


def reversals(track: PoseTrack) -> int:
    """Corrections: reversals of x and y (REVERSAL_MM) plus of roll, pitch and yaw
    (REVERSAL_DEG; yaw unwrapped)."""
    n = count_reversals(track.x_mm, REVERSAL_MM) + count_reversals(track.y_mm, REVERSAL_MM)
    yaw = np.unwrap(track.yaw_deg, period=360.0)
    for s in (track.roll_deg, track.pitch_deg, yaw):
        n += count_reversals(s, REVERSAL_DEG)
    return n


def time_to_green_s(track: PoseTrack) -> float | None:
    """Time from the start to the first pose whose state is 'at' (green)."""
    if track.state is None:
        return None
    for i, s in enumerate(track.state):
        if s == "at":
            return float(track.t[i] - track.t[0])
    return None


def green_runs(track: PoseTrack) -> list[tuple[float, float]]:
    """(start, end) of each unbroken green run; a state holds until the next pose."""
    runs: list[tuple[float, float]] = []
    if track.state is None:
        return runs
    start = None
    for i, s in enumerate(track.state):
        if s == "at" and start is None:
            start = track.t[i]
        elif s != "at" and start is not None:
            runs.append((float(start), float(track.t[i])))
            start = None
    if start is not None:
        runs.append((float(start), float(track.t[-1])))
    return runs


def time_to_held_green_s(track: PoseTrack, hold_s: float = DEFAULT_HOLD_S) -> float | None:
    """Time from the start until green has been held hold_s without a break: the first run
    at least hold_s long, at its start + hold_s."""
    for start, end in green_runs(track):
        if end - start >= hold_s - 1e-9:
            return float(start + hold_s - track.t[0])
    return None


def pose_error(track: PoseTrack, i: int, target: ProbePose) -> tuple[float, float]:
    """(distance on the pad mm, angle of the rotation between the orientations deg) from
    pose i to the target: the engine's own check_target measures."""
    d = float(np.hypot(track.x_mm[i] - target.x_mm, track.y_mm[i] - target.y_mm))
    r = euler_zyx_to_matrix(track.roll_deg[i], track.pitch_deg[i], track.yaw_deg[i])
    return d, float(rotation_angle_deg(r, target.rotation()))


def in_view_fraction(track: PoseTrack) -> float | None:
    """Σ Δt_i · v_i / T: the share of the time with every required structure in the image
    (each pose's v holds until the next pose)."""
    if track.in_view is None:
        return None
    if len(track) == 1:
        return float(track.in_view[0])
    dt = np.diff(track.t)
    return float(np.sum(dt * track.in_view[:-1]) / track.duration_s)
