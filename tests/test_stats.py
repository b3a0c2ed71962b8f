"""The claims' tests (lab.harness.stats): each against reference values computed here from
their definitions or scipy's own functions on fixed inputs, and the three verdicts where they
must fall: 9 of 10 against 10 of 10 cannot be decided, 2 of 10 against 10 of 10 can; an
interval that holds the threshold is undecided; a "no difference" claim holds only when the
difference is shown to be inside its margin."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from lab.harness.stats import (Decision, bootstrap_interval, compare_by_interval, compare_counts, compare_means,
                               equivalent_means, proportion_interval)


def test_nine_of_ten_against_ten_of_ten_is_undecided_and_two_of_ten_is_decided():
    close = compare_counts(9, 10, 10, 10, claim="less")
    assert close.verdict == "undecided" and close.holds is None and close.p_value > 0.05
    far = compare_counts(2, 10, 10, 10, claim="less")
    assert far.verdict == "holds" and far.p_value < 0.001
    assert compare_counts(10, 10, 2, 10, claim="less").verdict == "fails"  # the opposite is shown
    for test in ("barnard", "fisher"):
        assert compare_counts(9, 10, 10, 10, claim="less", test=test).verdict == "undecided"


def test_count_tests_are_scipys_exact_tests():
    table = [[2, 8], [10, 0]]
    assert compare_counts(2, 10, 10, 10, claim="less").p_value == sps.barnard_exact(table, alternative="less").pvalue
    assert compare_counts(2, 10, 10, 10, claim="less", test="fisher").p_value == sps.fisher_exact(table, "less")[1]
    assert compare_counts(2, 10, 10, 10, claim="different").p_value == sps.barnard_exact(table).pvalue
    # Fisher's one-sided p of 2/10 vs 10/10 by its definition: the hypergeometric tail.
    assert compare_counts(2, 10, 10, 10, claim="less", test="fisher").p_value == pytest.approx(
        sps.hypergeom(20, 12, 10).cdf(2), rel=1e-12)
    with pytest.raises(ValueError, match="claim must be"):
        compare_counts(1, 2, 1, 2, claim="bigger")


def test_proportion_intervals_are_wilsons_and_clopper_pearsons():
    low, high = proportion_interval(5, 35)
    p, n, z = 5 / 35, 35, sps.norm.ppf(0.975)  # Wilson's score interval, by its formula
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert (low, high) == pytest.approx((centre - half, centre + half), rel=1e-12)
    exact = proportion_interval(0, 10, method="exact")  # Clopper-Pearson at 0 of 10: [0, 1 - 0.025^(1/10)]
    assert exact[0] == 0.0 and exact[1] == pytest.approx(1 - 0.025 ** 0.1, rel=1e-10)
    with pytest.raises(ValueError, match="successes <= trials"):
        proportion_interval(3, 2)


def test_mean_comparison_is_welchs_interval_and_reads_it_three_ways():
    a, b = np.array([5.1, 6.0, 5.5, 6.2, 5.8]), np.array([3.9, 4.4, 4.1, 4.8, 4.0, 4.3])
    decision = compare_means(a, b, claim="greater")
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size  # Welch's interval by its formula
    dof = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    half = sps.t.ppf(0.975, dof) * math.sqrt(va + vb)
    diff = a.mean() - b.mean()
    assert decision.interval == pytest.approx((diff - half, diff + half), rel=1e-12)
    assert decision.verdict == "holds" and compare_means(a, b, claim="less").verdict == "fails"
    noisy = compare_means(a, a + np.array([0.5, -0.6, 0.4, -0.3, 0.1]), claim="greater")
    assert noisy.verdict == "undecided" and noisy.interval[0] < 0 < noisy.interval[1]
    paired = compare_means(a, a - 0.2 + np.array([0.01, -0.02, 0.0, 0.02, -0.01]), claim="greater", paired=True)
    assert paired.verdict == "holds" and paired.p_value == sps.ttest_rel(
        a, a - 0.2 + np.array([0.01, -0.02, 0.0, 0.02, -0.01])).pvalue


def test_equivalence_needs_the_difference_inside_the_margin_not_an_overlap():
    rng = np.random.default_rng(0)
    a, b = 40 + rng.standard_normal(40), 40.2 + rng.standard_normal(40)
    same = equivalent_means(a, b, margin=2.0)
    assert same.verdict == "holds" and same.p_value < 0.05
    # The same p as two one-sided Welch tests at the margin's ends.
    p1 = sps.ttest_ind(a + 2.0, b, equal_var=False, alternative="greater").pvalue
    p2 = sps.ttest_ind(a - 2.0, b, equal_var=False, alternative="less").pvalue
    assert same.p_value == pytest.approx(max(p1, p2), rel=1e-12)
    # Wide data: the intervals overlap, yet sameness is not shown.
    few = equivalent_means([10.0, 50.0, 30.0], [20.0, 45.0, 5.0], margin=2.0)
    assert few.verdict == "undecided"
    apart = equivalent_means(a, a + 10.0, margin=2.0)
    assert apart.verdict == "fails"
    with pytest.raises(ValueError, match="margin must be > 0"):
        equivalent_means(a, b, margin=0.0)


def test_bootstrap_intervals_are_seeded_and_scipys():
    x = np.array([3.0, 7.0, 2.0, 9.0, 4.0, 5.0, 8.0, 1.0, 6.0, 10.0])
    first = bootstrap_interval([x], np.median, seed=5)
    assert first == bootstrap_interval([x], np.median, seed=5)  # same seed, same interval
    reference = sps.bootstrap((x,), np.median, vectorized=False, n_resamples=9999, method="BCa",
                              rng=np.random.default_rng(5)).confidence_interval
    assert first == (reference.low, reference.high)
    y = x + np.array([2.5, -3.2, 1.1, 0.3, -2.4, 3.2, -1.0, 2.1, -0.4, 1.1])
    rho = bootstrap_interval([x, y], lambda u, v: sps.spearmanr(u, v)[0], seed=1, paired=True, n_resamples=999,
                             method="percentile")
    assert 0.0 < rho[0] < sps.spearmanr(x, y)[0] < rho[1] <= 1.0


def test_an_interval_that_holds_the_threshold_is_undecided():
    assert compare_by_interval((0.1, 0.4), 0.0, claim="greater", test="t", statistic=0.2).verdict == "holds"
    assert compare_by_interval((-0.1, 0.4), 0.0, claim="greater", test="t", statistic=0.2).verdict == "undecided"
    assert compare_by_interval((-0.4, -0.1), 0.0, claim="greater", test="t", statistic=-0.2).verdict == "fails"
    with pytest.raises(ValueError, match="verdict must be one of"):
        Decision("maybe", "t", 0.0)
