"""The attempt metrics (husp/assess/metrics.py) on synthetic trajectories with known
answers, and on seeded expert/novice populations (docs/assessment.md §2)."""

import math

import numpy as np
import pytest

from husp.assess import metrics as m
from husp.assess.stats import auc
from husp.assess.synthetic import concat, populations, reach
from husp.assess.track import PoseTrack, TrackError
from husp.cases.geometry import ProbePose


def line(n=101, rate=100.0, **cols):
    t = np.arange(n) / rate
    z = np.zeros(n)
    return PoseTrack(t, *(cols.get(k, z) for k in ("x", "y", "roll", "pitch", "yaw")))


def test_path_length_speed_of_a_square():
    # corners of a 30 mm square, walked once round: 120 mm in 4 s
    xs = [0, 30, 30, 0, 0]
    ys = [0, 0, 30, 30, 0]
    tr = PoseTrack(np.arange(5.0), np.array(xs), np.array(ys), *np.zeros((3, 5)))
    got = m.compute(tr)
    assert got.path_length_mm == pytest.approx(120.0)
    assert got.duration_s == pytest.approx(4.0)
    assert got.mean_speed_mm_s == pytest.approx(30.0)
    assert got.working_area_mm2 == pytest.approx(900.0)


def test_angular_path_counts_a_turn_once_across_the_yaw_wrap():
    # yaw 170 -> 190 (written -170): 20 degrees, not 340
    tr = PoseTrack(
        np.array([0.0, 1.0]),
        np.zeros(2),
        np.zeros(2),
        np.zeros(2),
        np.zeros(2),
        np.array([170.0, -170.0]),
    )
    assert m.angular_path_deg(tr) == pytest.approx(20.0)
    assert m.compute(tr).mean_angular_speed_deg_s == pytest.approx(20.0)
    # a rock of 10 degrees there and back in roll: 20 degrees
    roll = np.array([0.0, 10.0, 0.0])
    tr = PoseTrack(np.arange(3.0), np.zeros(3), np.zeros(3), roll, np.zeros(3), np.zeros(3))
    assert m.angular_path_deg(tr) == pytest.approx(20.0)


@pytest.mark.parametrize("amplitude,duration", [(40.0, 1.0), (10.0, 3.0), (80.0, 0.6)])
def test_minimum_jerk_reach_has_dimensionless_jerk_720(amplitude, duration):
    """x = A(10τ³ − 15τ⁴ + 6τ⁵): ∫ j² dt = 720 A²/T⁵, so T⁵/A² ∫ j² dt = 720, whatever A, T."""
    tr = reach((0, 0, 0, 0, 0), (amplitude, 0, 0, 0, 0), duration)
    got = m.compute(tr)
    assert got.dimensionless_jerk == pytest.approx(720.0, rel=2e-3)
    # mean |a| = (A/T²)·∫|60τ(1 − τ)(1 − 2τ)| dτ = (A/T²)·15/4
    assert got.mean_acceleration_mm_s2 == pytest.approx(amplitude / duration**2 * 15 / 4, rel=2e-2)
    # mean |j| = (A/T³)·∫|60 − 360τ + 360τ²| dτ = (A/T³)·40/√3
    assert got.mean_jerk_mm_s3 == pytest.approx(
        amplitude / duration**3 * 40 / math.sqrt(3), rel=2e-2
    )
    assert got.reversals == 0


def test_constant_speed_has_no_acceleration_and_a_submovement_more_jerk():
    v = 20.0
    tr = line(x=v * np.arange(201) / 100.0, n=201)
    got = m.compute(tr)
    assert got.mean_acceleration_mm_s2 == pytest.approx(0.0, abs=1e-6)
    assert got.mean_jerk_mm_s3 == pytest.approx(0.0, abs=1e-6)
    # two reaches of the same total length and time are less smooth than one
    one = m.compute(reach((0,) * 5, (40, 0, 0, 0, 0), 2.0)).dimensionless_jerk
    two = concat(
        reach((0,) * 5, (20, 0, 0, 0, 0), 1.0), reach((20, 0, 0, 0, 0), (40, 0, 0, 0, 0), 1.0)
    )
    assert m.compute(two).dimensionless_jerk > 3 * one


def test_too_short_a_track_has_no_derivatives():
    tr = line(n=4, x=np.arange(4.0))
    got = m.compute(tr)
    assert got.mean_acceleration_mm_s2 is None and got.dimensionless_jerk is None
    assert got.path_length_mm == pytest.approx(3.0)


def test_working_volume_of_a_sheared_prism():
    """The four corners of an s-square, level, then tilted by θ in pitch: the handle ends
    span two s-squares HANDLE_MM·(1 − cos θ) apart in depth (sheared by HANDLE_MM·sin θ),
    a prism of volume s²·L·(1 − cos θ)."""
    s, theta = 20.0, 30.0
    xs = np.array([0, s, s, 0] * 2, float)
    ys = np.array([0, 0, s, s] * 2, float)
    pitch = np.array([0.0] * 4 + [theta] * 4)
    tr = PoseTrack(np.arange(8.0), xs, ys, np.zeros(8), pitch, np.zeros(8))
    want = s * s * m.HANDLE_MM * (1 - math.cos(math.radians(theta)))
    assert m.working_volume_mm3(tr) == pytest.approx(want, rel=1e-6)
    # level throughout: a flat set of handle ends, no volume; the area is s²
    level = PoseTrack(np.arange(4.0), xs[:4], ys[:4], *np.zeros((3, 4)))
    assert m.working_volume_mm3(level) == 0.0
    assert m.working_area_mm2(level) == pytest.approx(s * s)
    # a single point or a line has no area
    assert m.working_area_mm2(line(x=np.linspace(0, 10, 101))) == 0.0


def test_reversals_count_turns_larger_than_the_threshold():
    t = np.arange(0, 6, 0.01)
    # a triangle wave of ±10 mm: up, down, up, down... 6 legs over 6 s = 5 turns
    x = 10 * (2 * np.abs((t % 2) / 2 - 0.5) * 2 - 1) * -1
    tr = PoseTrack(t, x, np.zeros_like(t), *np.zeros((3, len(t))))
    assert m.count_reversals(x, m.REVERSAL_MM) == 5
    assert m.reversals(tr) == 5
    # a tremor of ±0.5 mm on a straight slide counts none
    wobble = 0.5 * np.sin(2 * np.pi * 8 * t) + 5 * t
    assert m.count_reversals(wobble, m.REVERSAL_MM) == 0
    # yaw turning through ±180 is one smooth turn, not a reversal
    yaw = ((np.linspace(150, 250, len(t)) + 180) % 360) - 180
    tr = PoseTrack(t, *np.zeros((4, len(t))), yaw)
    assert m.reversals(tr) == 0


def states_track(states, dt=0.5, in_view=None):
    n = len(states)
    return PoseTrack(
        np.arange(n) * dt,
        *np.zeros((5, n)),
        state=tuple(states),
        in_view=None if in_view is None else np.array(in_view),
    )


def test_time_to_green_and_held_green():
    # t:       0     0.5    1    1.5   2    2.5  3    3.5  4    4.5
    states = ["far", "close", "at", "at", "close", "at", "at", "at", "at", "far"]
    tr = states_track(states)
    assert m.time_to_green_s(tr) == pytest.approx(1.0)
    # the first run holds 1.0 s (1 -> 2), the second 2.0 s (2.5 -> 4.5)
    assert m.green_runs(tr) == [(1.0, 2.0), (2.5, 4.5)]
    assert m.time_to_held_green_s(tr, hold_s=1.0) == pytest.approx(2.0)
    assert m.time_to_held_green_s(tr, hold_s=1.5) == pytest.approx(4.0)
    assert m.time_to_held_green_s(tr, hold_s=3.0) is None
    assert m.time_to_green_s(states_track(["far"] * 4)) is None
    assert m.time_to_green_s(line()) is None  # no states recorded


def test_in_view_fraction_is_time_weighted():
    t = np.array([0.0, 1.0, 4.0, 5.0])
    tr = PoseTrack(t, *np.zeros((5, 4)), in_view=np.array([True, False, True, True]))
    assert m.in_view_fraction(tr) == pytest.approx((1 + 1) / 5)
    assert m.in_view_fraction(line()) is None


def test_final_errors_against_the_target():
    target = ProbePose(x_mm=3.0, y_mm=4.0, roll_deg=0, pitch_deg=0, yaw_deg=25.0)
    tr = PoseTrack(
        np.array([0.0, 1.0]),
        np.array([9.0, 0.0]),
        np.zeros(2),
        np.zeros(2),
        np.zeros(2),
        np.array([0.0, 10.0]),
    )
    got = m.compute(tr, target=target)
    assert got.final_distance_mm == pytest.approx(5.0)
    assert got.final_angle_deg == pytest.approx(15.0)
    assert m.compute(tr).final_distance_mm is None


def test_identification_correct_and_response_time():
    ok = m.Identification("median nerve", "median nerve", t_asked=1.0, t_answered=3.5)
    wrong = m.Identification("median nerve", "ulnar artery", t_asked=1.0, t_answered=2.0)
    none = m.Identification("median nerve", None, t_asked=1.0, t_answered=None)
    tr = line()
    got = m.compute(tr, identification=ok)
    assert (got.identification_correct, got.response_time_s) == (1, 2.5)
    assert m.compute(tr, identification=wrong).identification_correct == 0
    assert m.compute(tr, identification=none).identification_correct == 0
    assert m.compute(tr, identification=none).response_time_s is None
    assert m.compute(tr).identification_correct is None


def test_bad_tracks_are_refused_with_the_row():
    with pytest.raises(TrackError, match="no poses"):
        PoseTrack(np.array([]), *np.zeros((5, 0)))
    with pytest.raises(TrackError, match="row 2 does not come after"):
        PoseTrack(np.array([0.0, 1.0, 1.0]), *np.zeros((5, 3)))
    with pytest.raises(TrackError, match="x_mm: row 1 is not finite"):
        PoseTrack(np.arange(3.0), np.array([0, np.nan, 0]), *np.zeros((4, 3)))
    with pytest.raises(TrackError, match="'green' is not one of"):
        states_track(["far", "green"])
    rows = [{"t_s": 0, "x_mm": 0, "y_mm": 0, "roll_deg": 0, "pitch_deg": 0, "yaw_deg": "1"}]
    with pytest.raises(TrackError, match="row 0: yaw_deg"):
        PoseTrack.from_rows(rows)


def test_from_rows_reads_the_recorders_rows_and_skips_standing_time():
    rows = [
        {
            "t_s": 0.0,
            "x_mm": 0,
            "y_mm": 0,
            "roll_deg": 0,
            "pitch_deg": 0,
            "yaw_deg": 0,
            "state": "far",
        },
        {
            "t_s": 0.0,
            "x_mm": 5,
            "y_mm": 0,
            "roll_deg": 0,
            "pitch_deg": 0,
            "yaw_deg": 0,
            "state": "far",
        },
        {
            "t_s": 1.0,
            "x_mm": 3,
            "y_mm": 4,
            "roll_deg": 0,
            "pitch_deg": 0,
            "yaw_deg": 0,
            "state": "at",
        },
    ]
    tr = PoseTrack.from_rows(rows)
    assert len(tr) == 2 and tr.state == ("far", "at")
    assert m.path_length_mm(tr) == pytest.approx(5.0)
    assert tr.until(0.5).t.tolist() == [0.0]


# the metrics Le Lous et al. (2020) found to tell experts from novices on a simulator
LITERATURE = [
    "duration_s",
    "path_length_mm",
    "mean_acceleration_mm_s2",
    "dimensionless_jerk",
    "working_volume_cm3",
]


def population_metrics(seed=10):
    from husp.assess.synthetic import HOLD_S, TARGET

    experts, novices = populations(20, seed)
    got = {}
    for name, group in (("experts", experts), ("novices", novices)):
        got[name] = [m.compute(tr, target=TARGET, hold_s=HOLD_S).as_dict() for tr in group]
    return got


def test_seeded_populations_come_apart_on_the_literature_metrics():
    got = population_metrics()
    for name in LITERATURE + ["reversals", "angular_path_deg", "time_to_held_green_s"]:
        e = [a[name] for a in got["experts"]]
        n = [a[name] for a in got["novices"]]
        assert None not in e and None not in n, name
        assert auc(e, n) >= 0.9, (name, auc(e, n))
    # both groups end on the target: the final error does not tell them apart
    e = [a["final_distance_mm"] for a in got["experts"]]
    n = [a["final_distance_mm"] for a in got["novices"]]
    assert 0.2 < auc(e, n) < 0.8
    # the expert's reach is near the minimum-jerk ideal (720), a novice's search far above it
    assert np.median([a["dimensionless_jerk"] for a in got["experts"]]) < 2000
    assert np.median([a["dimensionless_jerk"] for a in got["novices"]]) > 10_000
