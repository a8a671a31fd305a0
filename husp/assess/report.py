"""`husp assess export`: a class summary for the instructor that opens without HUSP — one
CSV per attempt (its pose track), attempts.csv (one row per attempt with its metrics) and
report.html with each trainee's learning curves embedded as PNG (docs/assessment.md §6)."""

from __future__ import annotations

import base64
import csv
import html
import time
from pathlib import Path

from husp.assess.db import TRACK_FIELDS, History
from husp.assess.metrics import METRIC_INFO
from husp.assess.plots import learning_curve_png

#: the curves drawn per trainee, case and exercise
CURVES = {
    "find_view": ("score", "duration_s", "path_length_mm", "dimensionless_jerk"),
    "identify": ("score", "response_time_s"),
    "name_structure": ("score", "response_time_s"),
}


def export(history: History, out: Path) -> int:
    """Write the export into `out` (made if needed); the number of attempts."""
    out = Path(out)
    (out / "attempts").mkdir(parents=True, exist_ok=True)
    attempts = history.attempts()
    names = list(METRIC_INFO)
    with (out / "attempts.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(
            [
                "id",
                "trainee",
                "case",
                "target",
                "exercise",
                "mode",
                "started_at",
                "passed",
                "score",
                *names,
            ]
        )
        for a in attempts:
            w.writerow(
                [
                    a["id"],
                    a["trainee"],
                    a["case"],
                    a["target"],
                    a["exercise"],
                    a["mode"],
                    time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(a["started_at"])),
                    a["passed"],
                    a["score"],
                    *(a["metrics"].get(k) for k in names),
                ]
            )
    for a in attempts:
        full = history.attempt(a["id"])
        with (out / "attempts" / f"attempt-{a['id']}.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow([*TRACK_FIELDS, "state", "in_view"])
            for r in full["track"]:
                w.writerow(
                    [*(r[k] for k in TRACK_FIELDS), r.get("state", ""), r.get("in_view", "")]
                )
    (out / "report.html").write_text(_html(attempts), encoding="utf-8")
    return len(attempts)


def _html(attempts: list[dict]) -> str:
    esc = html.escape
    parts = [
        "<!doctype html><meta charset='utf-8'><title>HUSP class report</title>",
        "<style>body{font:14px system-ui,sans-serif;margin:24px;max-width:1100px}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}"
        "img{margin:4px}</style>",
        f"<h1>HUSP class report</h1><p>{len(attempts)} attempts, written "
        f"{esc(time.strftime('%Y-%m-%d %H:%M'))}. Metrics: see HUSP's docs/assessment.md; "
        "one CSV per attempt in <code>attempts/</code>, all in <code>attempts.csv</code>.</p>",
    ]
    trainees = sorted({a["trainee"] for a in attempts})
    parts.append(
        "<h2>Summary</h2><table><tr><th>trainee</th><th>attempts</th><th>passed</th>"
        "<th>best score</th></tr>"
    )
    for t in trainees:
        mine = [a for a in attempts if a["trainee"] == t]
        best = max((a["score"] or 0) for a in mine)
        passed = sum(bool(a["passed"]) for a in mine)
        parts.append(
            f"<tr><td>{esc(t)}</td><td>{len(mine)}</td><td>{passed}</td><td>{best:g}</td></tr>"
        )
    parts.append("</table>")
    for t in trainees:
        parts.append(f"<h2>{esc(t)}</h2>")
        mine = [a for a in attempts if a["trainee"] == t]
        for key in sorted({(a["case"], a["exercise"]) for a in mine}):
            group = [a for a in mine if (a["case"], a["exercise"]) == key]
            parts.append(f"<h3>{esc(key[0])} · {esc(key[1])} ({len(group)} attempts)</h3><p>")
            for metric in CURVES[key[1]]:
                png = learning_curve_png(group, metric, f"{t}: {metric}")
                data = base64.b64encode(png).decode()
                parts.append(f"<img alt='{esc(metric)}' src='data:image/png;base64,{data}'>")
            parts.append("</p>")
    return "\n".join(parts)
