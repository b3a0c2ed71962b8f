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

from lab.harness.stats import (Decision, all_of, any_of, bootstrap_interval, compare_by_interval, compare_counts,
                               compare_mean_to, compare_means, compare_median_to, compare_medians, compare_rate,
                               compare_within, equivalent_means, equivalent_medians, median_ci,
                               median_difference_interval, observed, proportion_ci, proportion_interval)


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
    assert compare_counts(2, 10, 10, 10, claim="less").p_value == sps.barnard_exact(table).pvalue
    assert compare_counts(2, 10, 10, 10, claim="less", test="fisher").p_value == sps.fisher_exact(table)[1]
    assert compare_counts(2, 10, 10, 10, claim="different").p_value == sps.barnard_exact(table).pvalue
    # Fisher's two-sided p of 2/10 vs 10/10 by its definition: the tables no likelier than this one.
    hypergeom = sps.hypergeom(20, 12, 10)
    likely = hypergeom.pmf(np.arange(11))
    assert compare_counts(2, 10, 10, 10, claim="less", test="fisher").p_value == pytest.approx(
        likely[likely <= hypergeom.pmf(2) * (1 + 1e-7)].sum(), rel=1e-12)
    # The direction comes from the rates: the same two-sided p decides "less" for and "greater" against.
    assert compare_counts(2, 10, 10, 10, claim="greater").verdict == "fails"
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


def test_a_rate_against_a_share_is_read_off_clopper_pearsons_interval():
    # 10 of 10 cannot show a rate above 0.9 (the interval reaches down to 0.69); 36 of 36 can.
    ten = compare_rate(10, 10, 0.9, claim="greater")
    assert ten.verdict == "undecided" and ten.interval == pytest.approx((0.025 ** 0.1, 1.0), rel=1e-10)
    assert ten.p_value == pytest.approx(2 * 0.9 ** 10, rel=1e-12)  # equal-tailed: twice P(X >= 10)
    assert compare_rate(36, 36, 0.9, claim="greater").verdict == "holds"
    assert compare_rate(1, 10, 0.9, claim="greater").verdict == "fails"
    # "It happens at all" (a rate above 0): one case shows it, none cannot.
    assert compare_rate(1, 50, 0.0, claim="greater").verdict == "holds"
    assert compare_rate(0, 50, 0.0, claim="greater").verdict == "undecided"
    # "Never": no case in 72 trials puts the rate below 5 %; in 50 it does not.
    assert compare_rate(0, 72, 0.05, claim="less").verdict == "holds"
    assert compare_rate(0, 50, 0.05, claim="less").verdict == "undecided"


def test_a_mean_and_a_median_against_a_threshold():
    x = np.array([0.52, 0.55, 0.49, 0.58, 0.51, 0.54])
    below = compare_mean_to(x, 1.0, claim="less")
    ci = sps.ttest_1samp(x, 1.0).confidence_interval(0.95)
    assert below.verdict == "holds" and below.interval == (ci.low, ci.high) and below.statistic == x.mean()
    assert compare_mean_to(x, 0.53, claim="less").verdict == "undecided"
    trials = [2, 3, 2, 3, 2, 3, 3, 2, 2, 3]  # order statistics 2 and 9 of 10: [2, 3]
    assert compare_median_to(trials, 4.5, claim="greater").verdict == "fails"
    assert compare_median_to(trials, 3.5, claim="less").verdict == "holds"
    never = [5, 6, np.inf, np.inf, np.inf, np.inf, np.inf, np.inf, 7, 8]  # most never got there
    assert compare_median_to(never, 3.5, claim="less").verdict == "fails"
    assert compare_median_to(never, 3.5, claim="less").interval[1] == np.inf


def test_two_medians_combine_their_intervals_by_bonferronis_bound():
    a, b = list(np.arange(30.0, 50.0)), list(np.arange(10.0, 30.0))  # 20 runs each
    ma, mb = median_ci(a, 0.975), median_ci(b, 0.975)  # each at 97.5 %: both cover with >= 95 %
    assert median_difference_interval(a, b) == (ma["median_ci_low"] - mb["median_ci_high"],
                                                ma["median_ci_high"] - mb["median_ci_low"]) == (9.0, 31.0)
    assert median_ci(a, 0.95)["median_ci_low"] > ma["median_ci_low"]  # at 20 runs the 95 % interval is narrower
    assert compare_medians(a, b, claim="greater").verdict == "holds"
    assert compare_medians(b, a, claim="greater").verdict == "fails"
    # Non-inferiority: b is faster than a by far more than 5, so "a is not slower by more than 5" fails.
    assert compare_medians(b, a, claim="greater", threshold=-5.0).verdict == "fails"
    assert compare_medians(a, a, claim="greater", threshold=-15.0).verdict == "holds"
    # Both never reaching the criterion: the difference is unknown, not 0.
    never = [np.inf] * 10
    assert median_difference_interval(never, never) == (-np.inf, np.inf)
    assert compare_medians(never, a, claim="greater").verdict == "holds"  # later than every run of a
    assert compare_medians(never, never, claim="greater").verdict == "undecided"


def test_equivalent_medians_need_the_difference_inside_the_margin():
    a = [20.0, 21, 21, 22, 22, 22, 23, 23, 24, 24]
    assert equivalent_medians(a, [x + 1 for x in a], margin=5.0).verdict == "holds"
    assert equivalent_medians(a, [x + 20 for x in a], margin=5.0).verdict == "fails"
    wide = [5.0, 10, 20, 30, 40, 50, 60, 70, 80, np.inf]
    assert equivalent_medians(a, wide, margin=5.0).verdict == "undecided"
    with pytest.raises(ValueError, match="margin must be > 0"):
        equivalent_medians(a, a, margin=0.0)


def test_an_interval_inside_bounds_holds_outside_fails_across_is_undecided():
    def verdict(interval):
        return compare_within(interval, (1.8, 2.2), test="slope", statistic=sum(interval) / 2).verdict

    assert (verdict((1.9, 2.1)), verdict((2.3, 2.6)), verdict((1.7, 2.1))) == ("holds", "fails", "undecided")


def test_a_claim_of_several_parts_holds_only_when_each_does():
    yes, no = compare_rate(10, 10, 0.5, claim="greater"), compare_rate(0, 10, 0.5, claim="greater")
    maybe = compare_rate(7, 10, 0.5, claim="greater")
    assert all_of({"a": yes, "b": yes}).verdict == "holds"
    mixed = all_of({"a": yes, "b": maybe, "c": no})
    assert mixed.verdict == "fails" and mixed.test.startswith("each of 3 (c:") and mixed.interval == no.interval
    assert all_of({"a": yes, "b": maybe}).verdict == "undecided"
    assert set(mixed.detail["parts"]) == {"a", "b", "c"}
    # Holding, the part reported is the weakest: the interval nearest its threshold.
    near, far = compare_rate(9, 10, 0.3, claim="greater"), compare_rate(10, 10, 0.1, claim="greater")
    assert all_of({"far": far, "near": near}).test.startswith("each of 2 (near:")
    # An existence claim one run shows; a run that does not show it leaves it open.
    assert observed(True, test="one hour", statistic=3600.0).verdict == "holds"
    assert observed(False, test="one hour", statistic=12.0).verdict == "undecided"
    with pytest.raises(ValueError, match="at least one part"):
        all_of({})


def test_some_part_holding_is_tested_at_the_level_over_the_parts():
    strong, weak = compare_rate(10, 10, 0.5, claim="greater"), compare_rate(7, 10, 0.5, claim="greater")
    assert any_of({"a": weak, "b": strong}).verdict == "holds" and "(b:" in any_of({"a": weak, "b": strong}).test
    no = compare_rate(0, 10, 0.5, claim="greater")
    assert any_of({"a": no, "b": no}).verdict == "fails" and any_of({"a": no, "b": weak}).verdict == "undecided"
    # Bonferroni is the caller's: five parts each at 1 %; 9 of 10 above 0.5 holds at 5 % but not at 1 %.
    assert compare_rate(9, 10, 0.5, claim="greater").verdict == "holds"
    assert compare_rate(9, 10, 0.5, claim="greater", level=0.01).verdict == "undecided"
    parts = {str(i): compare_rate(9, 10, 0.5, claim="greater", level=0.01) for i in range(5)}
    assert any_of(parts).level == pytest.approx(0.05) and any_of(parts).verdict == "undecided"


def test_too_few_runs_for_the_stated_coverage_leave_a_median_claim_undecided():
    # One run, or five all above the threshold (chance 1/32 > 2.5 % under a median at it), decide nothing.
    assert compare_median_to([10.0], 4.5, claim="greater").verdict == "undecided"
    assert compare_median_to([6.0, 7, 8, 9, 10], 4.5, claim="greater").verdict == "undecided"
    assert compare_median_to([6.0, 7, 8, 9, 10, 11], 4.5, claim="greater").verdict == "holds"
    # Two medians need 7 runs each at 97.5 %; the equivalence's 95 % each needs 6.
    assert compare_medians([10.0] * 6, [1.0] * 6, claim="greater").verdict == "undecided"
    assert compare_medians([10.0] * 7, [1.0] * 7, claim="greater").verdict == "holds"
    assert equivalent_medians([3.0], [3.1], margin=5.0).verdict == "undecided"


def test_a_rates_p_value_is_the_exact_test_its_interval_inverts():
    # Undecided by Clopper-Pearson's interval, and so by its p (binomtest's likelihood p would be 0.033).
    decision = compare_rate(5, 10, 0.8, claim="less")
    assert decision.verdict == "undecided" and decision.p_value > 0.05
    assert decision.p_value == pytest.approx(2 * sps.binom.cdf(5, 10, 0.8), rel=1e-12)
    for k in range(11):
        for share in (0.2, 0.5, 0.8):
            d = compare_rate(k, 10, share, claim="greater")
            assert (d.verdict != "undecided") == (d.p_value < 0.05), (k, share)


def test_a_mean_refuses_runs_that_never_reached_the_criterion():
    with pytest.raises(ValueError, match="infinite"):
        compare_means([1.0, 2.0, np.inf], [5.0, 6.0, 7.0], claim="less")
    with pytest.raises(ValueError, match="infinite"):
        compare_means([1.0, 2.0, np.inf], [5.0, 6.0, 7.0], claim="less", paired=True)


def test_a_rate_summary_is_wilsons_interval_clamped_where_it_is_exact():
    assert proportion_ci(0, 10)["ci_low"] == 0.0 and proportion_ci(10, 10)["ci_high"] == 1.0
    low, high = proportion_interval(3, 10)
    assert (proportion_ci(3, 10)["ci_low"], proportion_ci(3, 10)["ci_high"]) == (low, high)
