"""AUC and the contrasting-groups cut score (husp/assess/stats.py) on seeded data."""

import numpy as np
import pytest
from scipy import stats

from husp.assess.stats import auc, contrasting_groups, separation


def test_auc_is_the_mann_whitney_share_with_ties_halved():
    rng = np.random.default_rng(3)
    e, n = rng.normal(0, 1, 17), rng.normal(1, 1, 23)
    n[3] = e[2]  # a tie
    want = stats.mannwhitneyu(n, e).statistic / (17 * 23)
    assert auc(e, n) == pytest.approx(want)
    assert auc([1, 2], [3, 4]) == 1.0 and auc([3, 4], [1, 2]) == 0.0
    assert auc([1, 2], [1, 2]) == 0.5


def test_separation_ci_brackets_the_auc_and_narrows_with_more_data():
    rng = np.random.default_rng(4)
    small = separation(rng.normal(0, 1, 10), rng.normal(1, 1, 10))
    big = separation(rng.normal(0, 1, 200), rng.normal(1, 1, 200))
    assert small.low <= small.auc <= small.high
    assert big.low <= big.auc <= big.high
    assert big.high - big.low < small.high - small.low
    # the true AUC of N(1,1) over N(0,1) is Φ(1/√2) = 0.760
    assert big.low < stats.norm.cdf(1 / np.sqrt(2)) < big.high
    with pytest.raises(ValueError, match="at least two"):
        separation([1.0], [2.0, 3.0])


def test_contrasting_groups_cut_at_the_density_crossing():
    # equal spreads: the cut is halfway, and each group is misclassified by the tail beyond it
    rng = np.random.default_rng(5)
    e = rng.normal(10, 2, 400)
    n = rng.normal(20, 2, 400)
    cut = contrasting_groups(e, n)
    assert cut.lower_is_better
    assert cut.cut == pytest.approx((cut.expert_mean + cut.novice_mean) / 2, rel=0.02)
    assert cut.experts_failed == pytest.approx(np.mean(e > cut.cut))
    assert cut.experts_failed < 0.02 and cut.novices_passed < 0.02
    assert cut.passes(11.0) and not cut.passes(19.0)
    # unequal spreads: the two fitted densities are equal at the cut, which lies between
    # the means, nearer the narrow group
    e = [4.0, 5.0, 6.0, 5.5, 4.5]
    n = [10.0, 20.0, 15.0, 25.0, 12.0]
    cut = contrasting_groups(e, n)
    pe = stats.norm.pdf(cut.cut, cut.expert_mean, cut.expert_sd)
    pn = stats.norm.pdf(cut.cut, cut.novice_mean, cut.novice_sd)
    assert pe == pytest.approx(pn, rel=1e-9)
    assert cut.expert_mean < cut.cut < (cut.expert_mean + cut.novice_mean) / 2
    # higher is better when the experts score higher
    up = contrasting_groups([0.9, 0.95, 0.85], [0.3, 0.5, 0.4])
    assert not up.lower_is_better and up.passes(0.9) and not up.passes(0.4)
    with pytest.raises(ValueError, match="same mean"):
        contrasting_groups([1.0, 2.0], [2.0, 1.0])
