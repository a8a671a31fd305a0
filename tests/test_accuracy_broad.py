"""A short run on one real BROAD trial at 30 Hz: the harness reproduces VQF's level of error
(guards the resampling, the metric and the frames) and our improved filter stays within a
generous bound."""

import numpy as np
import pytest

from husp.accuracy import broad, peers
from husp.accuracy.evaluate import evaluate
from husp.accuracy.resample import make_stream
from tests.conftest import require_shared

TRIAL = "02_undisturbed_slow_rotation_B.hdf5"


@pytest.fixture(scope="module")
def stream():
    trial = broad.load_trial(require_shared("data", "broad", TRIAL))
    return make_stream(trial, "30")


def test_broad_trial_loads_and_streams(stream):
    assert stream.rate == 30.0 and len(stream) > 5000
    assert np.isfinite(stream.ref[stream.movement]).all()


def test_vqf_at_30_hz_matches_the_anchor_level(stream):
    # VQF: 1.6 deg on this trial at 30 Hz (2.6 deg averaged over the undisturbed trials);
    # a half-period stamping error or a frame mistake moves it well past 2.5
    r = evaluate(stream, peers.FILTERS["vqf"], keep_series=False)
    assert r.total_rmse_deg < 2.5


def test_improved_filter_on_a_real_trial(stream):
    pytest.importorskip("husp.fusion")
    r = evaluate(stream, peers.FILTERS["husp"], keep_series=False)
    paper = evaluate(stream, peers.FILTERS["husp-paper"], keep_series=False)
    assert r.total_rmse_deg < 6.0  # 3.2 deg measured; VQF 1.6, the paper variant 8.1
    assert r.total_rmse_deg < paper.total_rmse_deg


def test_improved_with_no_step_is_the_paper_bit_for_bit(stream):
    """The improved variant with every step off runs the paper's equations: same floats."""
    import dataclasses

    from husp import fusion
    from husp.accuracy import frames

    g, a, m = (frames.imu_to_probe(x) for x in (stream.gyr, stream.acc, stream.mag))
    p = peers.husp_params("paper", stream.rate)
    paper = fusion.run_recording(g, a, m, stream.dt, p)
    none_p = dataclasses.replace(p, variant="improved", improved={"features": 0})
    none = fusion.run_recording(g, a, m, stream.dt, none_p)
    np.testing.assert_array_equal(none.euler, paper.euler)


def test_bench_writes_csv_markdown_and_plot(tmp_path):
    import csv
    import runpy

    from husp import REPO_ROOT

    data = tmp_path / "data"
    data.mkdir()
    (data / TRIAL).symlink_to(require_shared("data", "broad", TRIAL))
    bench = runpy.run_path(str(REPO_ROOT / "bench" / "accuracy.py"))
    out = tmp_path / "out"
    rc = bench["main"](
        ["--data", str(data), "--out", str(out), "--rates", "30", "--filters", "husp,vqf"]
    )
    assert rc == 0
    with open(out / "accuracy.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == [
        "trial", "rate", "filter", "heading_rmse_deg", "inclination_rmse_deg",
        "total_rmse_deg", "us_per_sample",
    ]  # fmt: skip
    assert {(r["trial"], r["rate"], r["filter"]) for r in rows} == {
        (TRIAL[:-5], "30", "husp"),
        (TRIAL[:-5], "30", "vqf"),
    }
    assert all(0 < float(r["total_rmse_deg"]) < 10 for r in rows)
    assert "BROAD" in (out / "accuracy.md").read_text()
    assert (out / f"{TRIAL[:-5]}.png").stat().st_size > 10_000
