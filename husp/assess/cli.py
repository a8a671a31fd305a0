"""`husp assess standard|discriminate|export` (docs/assessment.md §4, §6). The numeric
modules are imported in the commands, so that `husp --help` stays fast."""

from __future__ import annotations

import sys
from pathlib import Path

from husp.assess.db import EXERCISES

SCORE = "score"


def register(sub) -> None:
    p = sub.add_parser(
        "assess", help="standards, discrimination and export of the trainees' history"
    )
    a = p.add_subparsers(dest="assess_command", metavar="ASSESS", required=True)

    def groups(q, synthetic: bool) -> None:
        q.add_argument("--db", default=None, help="the history (default: the user's data folder)")
        q.add_argument("--experts", help="the expert group: trainee names, comma-separated")
        q.add_argument("--novices", help="the novice group: trainee names, comma-separated")
        q.add_argument("--case", default=None, help="only this case's attempts")
        q.add_argument("--exercise", default=None, choices=EXERCISES)
        if synthetic:
            q.add_argument(
                "--synthetic",
                action="store_true",
                help="the seeded synthetic populations instead of the history (20 each)",
            )

    s = a.add_parser("standard", help="a pass standard by the contrasting-groups method")
    groups(s, synthetic=True)
    s.add_argument("--metric", default=SCORE, help="the metric (default: %(default)s)")
    s.add_argument("--plot", default=None, help="PNG of the two groups' densities and the cut")
    s.set_defaults(func=_standard)

    d = a.add_parser("discriminate", help="how well each metric separates the two groups (AUC)")
    groups(d, synthetic=True)
    d.set_defaults(func=_discriminate)

    c = a.add_parser("course", help="a trainee's progress through a course file")
    c.add_argument("course", help="the course file (TOML)")
    c.add_argument("--trainee", required=True, help="the trainee's name or ID")
    c.add_argument("--db", default=None, help="the history (default: the user's data folder)")
    c.set_defaults(func=_course)

    e = a.add_parser("export", help="CSV per attempt and an HTML report for the instructor")
    e.add_argument("--db", default=None, help="the history (default: the user's data folder)")
    e.add_argument("--out", required=True, help="the folder to write")
    e.set_defaults(func=_export)


def _names(text: str | None, flag: str) -> list[str]:
    names = [n.strip() for n in (text or "").split(",") if n.strip()]
    if not names:
        raise SystemExit(f"husp assess: {flag} needs at least one trainee name")
    return names


def group_values(args) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """{metric: values} of the experts' and the novices' attempts (None values left out)."""
    if getattr(args, "synthetic", False):
        from husp.assess.metrics import compute
        from husp.assess.synthetic import HOLD_S, TARGET, populations

        experts, novices = populations()
        rows = [
            [compute(t, TARGET, HOLD_S).as_dict() for t in group] for group in (experts, novices)
        ]
    else:
        from husp.assess.db import History, HistoryError

        want = [_names(args.experts, "--experts"), _names(args.novices, "--novices")]
        try:
            with History(args.db) as h:
                rows = []
                for names in want:
                    got = []
                    for n in names:
                        for at in h.attempts(n, args.case, args.exercise):
                            got.append({**at["metrics"], SCORE: at["score"]})
                    rows.append(got)
        except HistoryError as e:
            raise SystemExit(f"husp assess: {e}") from None
    out = []
    for group in rows:
        values: dict[str, list[float]] = {}
        for r in group:
            for k, v in r.items():
                if v is not None:
                    values.setdefault(k, []).append(float(v))
        out.append(values)
    return out[0], out[1]


def _standard(args) -> int:
    from husp.assess.metrics import METRIC_INFO
    from husp.assess.stats import contrasting_groups

    if args.metric != SCORE and args.metric not in METRIC_INFO:
        print(f"husp assess standard: unknown metric {args.metric!r}", file=sys.stderr)
        return 2
    experts, novices = group_values(args)
    e, n = experts.get(args.metric, []), novices.get(args.metric, [])
    try:
        cut = contrasting_groups(e, n)
    except ValueError as err:
        print(f"husp assess standard: {args.metric}: {err}", file=sys.stderr)
        return 1
    side = "at most" if cut.lower_is_better else "at least"
    print(
        f"metric {args.metric}: experts {cut.expert_mean:.4g} ± {cut.expert_sd:.3g} (n={len(e)}),"
        f" novices {cut.novice_mean:.4g} ± {cut.novice_sd:.3g} (n={len(n)})"
    )
    print(f"cut score: {cut.cut:.4g} (pass: {side} {cut.cut:.4g})")
    print(
        f"misclassified: {cut.experts_failed:.0%} of the experts fail, "
        f"{cut.novices_passed:.0%} of the novices pass"
    )
    if args.plot:
        from husp.assess.plots import standard_plot

        standard_plot(e, n, cut, args.metric, Path(args.plot))
        print(f"plot: {args.plot}")
    return 0


def _discriminate(args) -> int:
    from husp.assess.metrics import METRIC_INFO
    from husp.assess.stats import separation

    experts, novices = group_values(args)
    print(f"{'metric':28s} {'experts':>10s} {'novices':>10s}  AUC [95% CI]   (n experts, novices)")
    import numpy as np

    for name in [SCORE, *METRIC_INFO]:
        e, n = experts.get(name, []), novices.get(name, [])
        if len(e) < 2 or len(n) < 2:
            continue
        s = separation(e, n)
        print(
            f"{name:28s} {np.median(e):10.4g} {np.median(n):10.4g}  "
            f"{s.auc:.2f} [{s.low:.2f}, {s.high:.2f}]   ({len(e)}, {len(n)})"
        )
    print(
        "AUC: the share of (expert, novice) pairs in which the novice's value is the higher;"
        " 0.5 tells nothing (medians shown)"
    )
    return 0


def _export(args) -> int:
    from husp.assess.db import History, HistoryError
    from husp.assess.report import export

    try:
        with History(args.db) as h:
            written = export(h, Path(args.out))
    except HistoryError as e:
        print(f"husp assess export: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"husp assess export: {args.out}: {e.strerror or e}", file=sys.stderr)
        return 1
    print(f"wrote {written} attempts to {args.out} (open {Path(args.out) / 'report.html'})")
    return 0


def _course(args) -> int:
    from husp.assess.course import MASTERY_RUN, CourseError, load_course
    from husp.assess.db import History, HistoryError

    try:
        course = load_course(Path(args.course))
        with History(args.db) as h:
            attempts = h.attempts(trainee=args.trainee)
    except (CourseError, HistoryError) as e:
        print(f"husp assess course: {e}", file=sys.stderr)
        return 1
    print(f"{course.title} — {args.trainee} (mastered: passed {MASTERY_RUN} times in a row)")
    for i, p in enumerate(course.progress(attempts), 1):
        s = p["step"]
        state = "mastered" if p["mastered"] else "open" if p["unlocked"] else "locked"
        print(
            f"{i}. {s.case} / {s.target}: {s.exercise} ({s.mode}) — {state}, "
            f"{p['passed']} of {p['attempts']} attempts passed"
        )
    return 0
