"""How well a metric separates two groups, and the contrasting-groups cut score
(docs/assessment.md §4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

BOOTSTRAP_RESAMPLES = 2000


@dataclass(frozen=True)
class Separation:
    """AUC = P(a novice's value > an expert's) + ½ P(tie), with its 95 % bootstrap CI."""

    auc: float
    low: float
    high: float
    n_experts: int
    n_novices: int


def auc(experts, novices) -> float:
    """The Mann–Whitney U of the novices over the experts, / (n_e · n_n) (the share of
    (expert, novice) pairs where the novice's value is higher, ties half): 1 when every
    novice's value is above every expert's, 0.5 when the metric tells nothing."""
    return float(_auc(np.asarray(experts, float), np.asarray(novices, float)))


def _auc(e: np.ndarray, n: np.ndarray, axis: int = -1) -> np.ndarray:
    """The pairwise count behind U, on the last axis (batches of resamples at once)."""
    e, n = np.moveaxis(e, axis, -1), np.moveaxis(n, axis, -1)
    diff = n[..., None, :] - e[..., :, None]
    return np.mean((diff > 0) + 0.5 * (diff == 0), axis=(-2, -1))


def separation(experts, novices, seed: int = 0) -> Separation:
    """AUC with a 95 % percentile bootstrap CI (each group resampled on its own)."""
    e, n = np.asarray(experts, float), np.asarray(novices, float)
    if len(e) < 2 or len(n) < 2:
        raise ValueError("each group needs at least two attempts")
    value = auc(e, n)
    if np.ptp(np.concatenate([e, n])) == 0:
        return Separation(value, value, value, len(e), len(n))
    res = stats.bootstrap(
        (e, n),
        _auc,
        n_resamples=BOOTSTRAP_RESAMPLES,
        vectorized=True,
        batch=200,
        paired=False,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    ci = res.confidence_interval
    return Separation(value, float(ci.low), float(ci.high), len(e), len(n))


@dataclass(frozen=True)
class CutScore:
    """The contrasting-groups standard: `cut` where the two groups' fitted normal densities
    cross, between their means; who falls on the wrong side of it."""

    cut: float
    lower_is_better: bool
    expert_mean: float
    expert_sd: float
    novice_mean: float
    novice_sd: float
    experts_failed: float  # fraction of experts on the novices' side
    novices_passed: float  # fraction of novices on the experts' side

    def passes(self, value: float) -> bool:
        return value <= self.cut if self.lower_is_better else value >= self.cut


def contrasting_groups(experts, novices) -> CutScore:
    """Fit a normal density to each group's scores; the cut score is where the two cross
    between the means (the root of N(x; μe, σe) = N(x; μn, σn) that lies there)."""
    e, n = np.asarray(experts, float), np.asarray(novices, float)
    if len(e) < 2 or len(n) < 2:
        raise ValueError("each group needs at least two attempts")
    me, se = float(np.mean(e)), float(np.std(e, ddof=1))
    mn, sn = float(np.mean(n)), float(np.std(n, ddof=1))
    if me == mn:
        raise ValueError("the two groups have the same mean: the metric cannot set a standard")
    floor = 1e-9 * max(abs(me), abs(mn), 1.0)  # a group of equal scores: a very narrow normal
    se, sn = max(se, floor), max(sn, floor)
    cut = _density_crossing(me, se, mn, sn)
    lower = me < mn
    if lower:
        failed, passed = np.mean(e > cut), np.mean(n <= cut)
    else:
        failed, passed = np.mean(e < cut), np.mean(n >= cut)
    return CutScore(cut, lower, me, se, mn, sn, float(failed), float(passed))


def _density_crossing(m1: float, s1: float, m2: float, s2: float) -> float:
    """x between m1 and m2 with N(x; m1, s1) = N(x; m2, s2): log densities equal gives
    a x² + b x + c = 0."""
    if abs(s1 - s2) < 1e-12 * max(s1, s2):
        return (m1 + m2) / 2
    a = 1 / s2**2 - 1 / s1**2
    b = 2 * (m1 / s1**2 - m2 / s2**2)
    c = m2**2 / s2**2 - m1**2 / s1**2 + 2 * np.log(s2 / s1)
    roots = np.roots([a, b, c])
    roots = roots[np.isreal(roots)].real
    lo, hi = min(m1, m2), max(m1, m2)
    inside = [r for r in roots if lo <= r <= hi]
    if inside:
        return float(inside[0])
    return float(min(roots, key=lambda r: abs(r - (m1 + m2) / 2))) if len(roots) else (m1 + m2) / 2
