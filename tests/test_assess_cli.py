"""`husp assess standard|discriminate|export` on a history of seeded synthetic attempts
(husp/assess/cli.py, docs/assessment.md §4, §6)."""

import csv
import re

import pytest

from husp.assess.db import Attempt, History
from husp.assess.metrics import compute
from husp.assess.stats import contrasting_groups
from husp.assess.synthetic import HOLD_S, TARGET, populations
from husp.cli import main


@pytest.fixture(scope="module")
def history(tmp_path_factory):
    path = tmp_path_factory.mktemp("h") / "history.sqlite"
    experts, novices = populations(12, seed=3)
    with History(path) as h:
        for who, group in (("e", experts), ("n", novices)):
            for i, tr in enumerate(group):
                m = compute(tr, TARGET, HOLD_S).as_dict()
                rows = [
                    {
                        "t_s": t,
                        "x_mm": x,
                        "y_mm": y,
                        "roll_deg": r,
                        "pitch_deg": p,
                        "yaw_deg": w,
                        "state": s,
                    }
                    for t, x, y, r, p, w, s in zip(
                        tr.t,
                        tr.x_mm,
                        tr.y_mm,
                        tr.roll_deg,
                        tr.pitch_deg,
                        tr.yaw_deg,
                        tr.state,
                        strict=True,
                    )
                ]
                h.add_attempt(
                    Attempt(
                        f"{who}{i % 3}",
                        "wrist",
                        "t1",
                        "find_view",
                        "practice",
                        rows,
                        m,
                        passed=True,
                        score=100 - m["duration_s"],
                    )
                )
    return path


def test_standard_prints_the_contrasting_groups_cut_and_plots_it(history, tmp_path, capsys):
    png = tmp_path / "cut.png"
    code = main(
        [
            "assess",
            "standard",
            "--db",
            str(history),
            "--experts",
            "e0,e1,e2",
            "--novices",
            "n0,n1,n2",
            "--metric",
            "path_length_mm",
            "--plot",
            str(png),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    with History(history) as h:
        e = [a["metrics"]["path_length_mm"] for a in h.attempts() if a["trainee"][0] == "e"]
        n = [a["metrics"]["path_length_mm"] for a in h.attempts() if a["trainee"][0] == "n"]
    want = contrasting_groups(e, n)
    got = float(re.search(r"cut score: ([\d.e+-]+)", out).group(1))
    assert got == pytest.approx(want.cut, rel=1e-3)
    assert "pass: at most" in out and "of the experts fail" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the score, where higher is better
    assert (
        main(
            [
                "assess",
                "standard",
                "--db",
                str(history),
                "--experts",
                "e0,e1,e2",
                "--novices",
                "n0,n1,n2",
            ]
        )
        == 0
    )
    assert "pass: at least" in capsys.readouterr().out


def test_standard_refuses_what_it_cannot_do(history, capsys):
    assert (
        main(
            [
                "assess",
                "standard",
                "--db",
                str(history),
                "--experts",
                "e0",
                "--novices",
                "n0",
                "--metric",
                "nonsense",
            ]
        )
        == 2
    )
    assert "unknown metric 'nonsense'" in capsys.readouterr().err
    assert (
        main(["assess", "standard", "--db", str(history), "--experts", "nobody", "--novices", "n0"])
        == 1
    )
    assert "at least two attempts" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="--experts needs at least one trainee"):
        main(["assess", "standard", "--db", str(history), "--novices", "n0"])


def test_discriminate_reports_each_metrics_auc(history, capsys):
    assert (
        main(
            [
                "assess",
                "discriminate",
                "--db",
                str(history),
                "--experts",
                "e0,e1,e2",
                "--novices",
                "n0,n1,n2",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    rows = {ln.split()[0]: ln for ln in out.splitlines()[1:-1]}
    assert re.search(r"1\.00 \[1\.00, 1\.00\]\s+\(12, 12\)$", rows["path_length_mm"])
    auc_final = float(rows["final_distance_mm"].split()[3])
    assert 0.1 < auc_final < 0.9
    assert main(["assess", "discriminate", "--synthetic"]) == 0
    assert "(20, 20)" in capsys.readouterr().out


def test_export_writes_csv_per_attempt_and_a_self_contained_report(history, tmp_path, capsys):
    out = tmp_path / "export"
    assert main(["assess", "export", "--db", str(history), "--out", str(out)]) == 0
    with (out / "attempts.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 24 and {"path_length_mm", "dimensionless_jerk"} <= set(rows[0])
    track = list(csv.DictReader((out / "attempts" / f"attempt-{rows[0]['id']}.csv").open()))
    assert track[0]["state"] in ("at", "close", "far") and float(track[-1]["x_mm"]) > 30
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 6 * 4  # 6 trainees x 4 curves
    assert not re.search(r"(src|href)=['\"]?(https?:|/)", page)  # nothing outside the file
    bad = tmp_path / "afile"
    bad.write_text("x")
    assert main(["assess", "export", "--db", str(history), "--out", str(bad)]) == 1
    assert "husp assess export" in capsys.readouterr().err
