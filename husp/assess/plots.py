"""The assessment's plots (matplotlib, headless): the contrasting-groups standard and a
trainee's learning curves (docs/assessment.md §4, §6)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np


def _figure(w=6.0, h=3.2):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.subplots(figsize=(w, h), dpi=100)


def standard_plot(experts, novices, cut, metric: str, path: Path) -> None:
    """Both groups' values (rugs), their fitted normal densities and the cut score."""
    from scipy import stats

    plt, (fig, ax) = _figure()
    lo = min(min(experts), min(novices))
    hi = max(max(experts), max(novices))
    pad = 0.15 * (hi - lo or 1.0)
    x = np.linspace(lo - pad, hi + pad, 400)
    for vals, m, s, colour, label in (
        (experts, cut.expert_mean, cut.expert_sd, "#1f77b4", "experts"),
        (novices, cut.novice_mean, cut.novice_sd, "#d62728", "novices"),
    ):
        ax.plot(x, stats.norm.pdf(x, m, s), color=colour, label=f"{label} (n={len(vals)})")
        ax.plot(vals, np.zeros(len(vals)), "|", color=colour, markersize=12)
    ax.axvline(cut.cut, color="k", linestyle="--", label=f"cut {cut.cut:.3g}")
    ax.set_xlabel(metric)
    ax.set_ylabel("fitted density")
    ax.legend(frameon=False)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def learning_curve_png(attempts: list[dict], metric: str, title: str, standard=None) -> bytes:
    """PNG of one metric over a trainee's attempts in order (passed filled, failed hollow),
    with the standard as a line when there is one."""
    plt, (fig, ax) = _figure(5.0, 2.6)
    xs = np.arange(1, len(attempts) + 1)
    ys = [a["score"] if metric == "score" else a["metrics"].get(metric) for a in attempts]
    ys = [np.nan if v is None else v for v in ys]
    ax.plot(xs, ys, "-", color="#888")
    for x, y, a in zip(xs, ys, attempts, strict=True):
        ax.plot(
            x,
            y,
            "o",
            color="#2ca02c" if a["passed"] else "#d62728",
            fillstyle="full" if a["passed"] else "none",
        )
    if standard is not None:
        ax.axhline(standard, color="k", linestyle="--", linewidth=1)
    if metric == "dimensionless_jerk" and np.nanmin(ys) > 0:
        ax.set_yscale("log")  # from 720 (one smooth reach) to millions (a search)
    ax.set_xlabel("attempt")
    ax.set_ylabel(metric)
    ax.set_title(title, fontsize=10)
    ax.set_xticks(xs)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
