"""The tests a claim is decided by, each on ``scipy.stats`` (no distribution written by hand),
each returning a ``Decision``: the verdict at a stated level, the test's name, its statistic,
and its p-value or interval; and the summary intervals the aggregates report.

A claim's data can decide it or not: ``holds`` and ``fails`` need the test to reject at the
level (the claim's direction for ``holds``, the opposite for ``fails``, where a claim names
one), and anything else is ``undecided``, a third verdict that REPORT.md counts apart; a point
comparison that chance alone could produce (9 of 10 against 10 of 10) is never a verdict.

One convention for every directional rule: the two-sided ``1 - level`` interval (95 %) must lie
wholly on the claim's side of its threshold for ``holds``, wholly on the other side for
``fails`` (each a one-sided test at ``level / 2``). Equivalence ("no difference") is the two
one-sided tests at ``level`` each, that is, the ``1 - 2 level`` interval (90 %) inside the
stated margin.

- counts: ``compare_counts`` (Barnard's exact test of two binomial proportions; Fisher's
  on request), ``compare_rate`` (one rate against a stated share, by Clopper-Pearson's
  interval), ``proportion_interval`` and ``proportion_ci`` (Wilson's score interval);
- means: ``compare_means`` (Welch's interval of the difference, or a paired one),
  ``compare_mean_to`` (a one-sample t interval against a threshold), ``mean_ci``;
- "no difference": ``equivalent_means`` (two one-sided tests within a stated margin, in the
  claim's units) and ``equivalent_medians``;
- medians: ``median_ci`` (the order-statistic interval: distribution-free, exact, and it
  handles a censored "never reached" as larger than every value reached, which a bootstrap
  of the median does not), ``compare_median_to``, ``compare_medians`` and
  ``median_difference_interval`` (two medians' intervals combined by Bonferroni's bound);
- ratios, slopes and rank correlations: ``bootstrap_interval`` (seeded, BCa or percentile)
  with ``compare_by_interval`` (an interval against a threshold) or ``compare_within`` (an
  interval inside stated bounds);
- ``all_of`` (a claim over several comparisons, each at the level: an intersection-union test),
  ``any_of`` (some comparison holds, each at the level over their number: Bonferroni) and ``observed`` (an existence claim one run shows, as the paper's own one run did).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from scipy import stats

__all__ = ["Decision", "InsufficientData", "LEVEL", "VERDICTS", "all_of", "any_of", "bootstrap_interval",
           "compare_by_interval", "compare_counts", "compare_mean_to", "compare_means", "compare_median_to",
           "compare_medians", "compare_rate", "compare_within", "equivalent_means", "equivalent_medians", "mean_ci",
           "median_ci", "median_difference_interval", "observed", "proportion_ci", "proportion_interval"]

VERDICTS = ("holds", "fails", "undecided")


class InsufficientData(ValueError):
    """The runs cannot be tested as the rule needs: too few finite values or pairs, or the
    records a comparison needs are not there. ``Claim.evaluate`` makes the claim undecided."""

LEVEL = 0.05  # the default significance level, as issue 40 states it (a paper's own, where it gives one)


@dataclass(frozen=True)
class Decision:
    """A claim's verdict and the evidence for it: ``test`` (what was computed), ``statistic``,
    ``p_value`` (None for interval rules), ``interval`` (None for pure tests), ``level``."""

    verdict: str
    test: str
    statistic: float
    p_value: float | None = None
    interval: tuple[float, float] | None = None
    level: float = LEVEL
    detail: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    @property
    def holds(self) -> bool | None:
        """True, False, or None when the data cannot decide."""
        return {"holds": True, "fails": False, "undecided": None}[self.verdict]

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["interval"] = list(self.interval) if self.interval is not None else None
        return out


def _verdict(rejects_for: bool, rejects_against: bool) -> str:
    return "holds" if rejects_for else "fails" if rejects_against else "undecided"


def proportion_interval(successes: int, trials: int, level: float = 0.95, method: str = "wilson") -> tuple[float, float]:
    """The ``level`` interval of a proportion: Wilson's score interval (``"wilson"``, inside
    [0, 1], not degenerate at 0 or ``trials``) or Clopper-Pearson's (``"exact"``)."""
    if not 0 <= successes <= trials or trials < 1:
        raise ValueError(f"need 0 <= successes <= trials and trials >= 1, got {successes} of {trials}")
    ci = stats.binomtest(int(successes), int(trials)).proportion_ci(confidence_level=level, method=method)
    return float(ci.low), float(ci.high)


def compare_counts(k1: int, n1: int, k2: int, n2: int, *, claim: str, level: float = LEVEL,
                   test: str = "barnard") -> Decision:
    """Whether the first rate ``k1/n1`` is above (``claim="greater"``), below (``"less"``) or
    unlike (``"different"``) the second ``k2/n2``: an exact two-sided test of the 2x2 table at
    ``level``, read as every directional rule here is: rejecting with the rates in the claim's
    direction holds, in the other direction fails, not rejecting is undecided. Barnard's test
    (unconditional, more powerful for small counts) by default; ``test="fisher"`` for Fisher's."""
    table = [[int(k1), int(n1) - int(k1)], [int(k2), int(n2) - int(k2)]]
    if min(table[0] + table[1]) < 0:
        raise ValueError(f"counts must satisfy 0 <= k <= n, got {k1}/{n1} and {k2}/{n2}")
    if claim not in ("greater", "less", "different"):
        raise ValueError(f"claim must be 'greater', 'less' or 'different', got {claim!r}")
    if test == "barnard":
        p_value = float(stats.barnard_exact(table, alternative="two-sided").pvalue)
    elif test == "fisher":
        p_value = float(stats.fisher_exact(table, alternative="two-sided")[1])
    else:
        raise ValueError(f"test must be 'barnard' or 'fisher', got {test!r}")
    rate1, rate2 = k1 / n1, k2 / n2
    rejects = p_value < level
    if claim == "different":
        verdict = "holds" if rejects else "undecided"
    else:
        toward = rate1 > rate2 if claim == "greater" else rate1 < rate2
        verdict = _verdict(rejects and toward, rejects and not toward)
    name = f"{'Barnard' if test == 'barnard' else 'Fisher'}'s exact test (two-sided), {k1}/{n1} vs {k2}/{n2}"
    return Decision(verdict, name, statistic=rate1 - rate2, p_value=p_value, level=level,
                    detail={"rates": [rate1, rate2]})


def compare_means(a: Sequence[float], b: Sequence[float], *, claim: str, level: float = LEVEL,
                  paired: bool = False) -> Decision:
    """Whether mean(a) is above (``claim="greater"``) or below (``"less"``) mean(b), by the
    two-sided ``1 - level`` interval of the difference (Welch's, or the paired t interval):
    holds when the interval lies on the claim's side of 0, fails when it lies on the other,
    undecided when it holds 0."""
    a, b = _pairs(a, b) if paired else (_finite(a), _finite(b))
    if paired:
        result = stats.ttest_rel(a, b)
        name = f"paired t interval of the difference (n = {a.size})"
    else:
        result = stats.ttest_ind(a, b, equal_var=False)
        name = f"Welch's interval of the difference of means (n = {a.size}, {b.size})"
    ci = result.confidence_interval(1.0 - level)
    return compare_by_interval((float(ci.low), float(ci.high)), 0.0, claim=claim, test=name, level=level,
                               statistic=float(np.mean(a - b) if paired else np.mean(a) - np.mean(b)),
                               p_value=float(result.pvalue))


def equivalent_means(a: Sequence[float], b: Sequence[float], *, margin: float, level: float = LEVEL,
                     paired: bool = False) -> Decision:
    """Whether mean(a) and mean(b) are the same within ``±margin`` (the claim's units), by two
    one-sided t tests (Welch's, or paired) at ``level``: holds when both reject (the
    difference is inside the margin), fails when the ``1 - 2 level`` interval of the
    difference lies wholly outside the margin, undecided otherwise (too few runs to tell)."""
    if not margin > 0:
        raise ValueError(f"margin must be > 0, got {margin!r}")
    a, b = _pairs(a, b) if paired else (_finite(a), _finite(b))
    if paired:
        d = a - b
        p_low = float(stats.ttest_1samp(d, -margin, alternative="greater").pvalue)
        p_high = float(stats.ttest_1samp(d, margin, alternative="less").pvalue)
        ci = stats.ttest_1samp(d, 0.0).confidence_interval(1.0 - 2 * level)
        diff, name = float(np.mean(d)), f"paired TOST within ±{margin:g} (n = {d.size})"
    else:
        p_low = float(stats.ttest_ind(a + margin, b, equal_var=False, alternative="greater").pvalue)
        p_high = float(stats.ttest_ind(a - margin, b, equal_var=False, alternative="less").pvalue)
        ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(1.0 - 2 * level)
        diff, name = float(np.mean(a) - np.mean(b)), f"Welch TOST within ±{margin:g} (n = {a.size}, {b.size})"
    low, high = float(ci.low), float(ci.high)
    p_value = max(p_low, p_high)
    outside = low > margin or high < -margin
    return Decision(_verdict(p_value < level, outside), name, statistic=diff, p_value=p_value, interval=(low, high),
                    level=level, detail={"margin": margin})


def bootstrap_interval(data: Sequence[Sequence[float]], statistic: Callable[..., float], *, seed: int,
                       level: float = 0.95, paired: bool = False, n_resamples: int = 9999,
                       method: str = "BCa") -> tuple[float, float]:
    """The bootstrap ``level`` interval of ``statistic(*data)`` (``data``: one sample, or
    several resampled together row by row with ``paired``), drawn from a generator seeded by
    ``seed``: the same seed gives the same interval. BCa by default; ``method="percentile"``
    for a statistic whose jackknife is degenerate (a rank correlation near ±1: BCa's
    acceleration is then 0/0)."""
    samples = tuple(np.asarray(d, dtype=np.float64) for d in data)
    if min(s.size for s in samples) < 2:
        raise InsufficientData(f"a bootstrap needs at least 2 values per sample, got {[s.size for s in samples]}")
    result = stats.bootstrap(samples, statistic, paired=paired, vectorized=False, n_resamples=n_resamples,
                             confidence_level=level, method=method, rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def compare_by_interval(interval: tuple[float, float], threshold: float, *, claim: str, test: str, statistic: float,
                        level: float = LEVEL, p_value: float | None = None) -> Decision:
    """Whether a statistic is above (``claim="greater"``) or below (``"less"``) ``threshold``,
    by its two-sided ``1 - level`` interval: holds when the interval lies wholly on the
    claim's side, fails when it lies wholly on the other, undecided when it holds the threshold."""
    low, high = interval
    if claim not in ("greater", "less"):
        raise ValueError(f"claim must be 'greater' or 'less', got {claim!r}")
    above, below = low > threshold, high < threshold
    verdict = _verdict(above if claim == "greater" else below, below if claim == "greater" else above)
    return Decision(verdict, test, statistic=float(statistic), p_value=p_value, interval=(float(low), float(high)),
                    level=level, detail={"threshold": threshold})


def _finite(values: Sequence[float]) -> np.ndarray:
    """The values without NaN ("not computed"); an infinite one (a criterion never reached) is
    refused: a mean of the runs that got there would hide the others (use the median tests)."""
    x = np.asarray(values, dtype=np.float64)
    if np.isinf(x).any():
        raise ValueError(f"{int(np.isinf(x).sum())} infinite value(s): a mean cannot carry them; compare medians")
    x = x[~np.isnan(x)]
    if x.size < 2:
        raise InsufficientData(f"a comparison of means needs at least 2 finite values, got {x.size}")
    return x


def _pairs(a: Sequence[float], b: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of ``a`` and ``b`` (run by run) where both are finite."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"a paired comparison needs as many values in a as in b, got {a.size} and {b.size}")
    if np.isinf(a).any() or np.isinf(b).any():
        raise ValueError("infinite value(s): a mean of paired differences cannot carry them; compare medians")
    keep = ~np.isnan(a) & ~np.isnan(b)
    if keep.sum() < 2:
        raise InsufficientData(f"a paired comparison needs at least 2 finite pairs, got {int(keep.sum())}")
    return a[keep], b[keep]


# --- summary intervals (the aggregates' and the claims' shared numbers) ---------------------------

def mean_ci(values: Sequence[float], level: float = 0.95) -> dict[str, float]:
    """Mean and Student-t confidence interval over the finite values (NaN bounds if n < 2)."""
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return {"mean": float("nan"), "ci_low": float("nan"), "ci_high": float("nan"), "n": 0}
    mean = float(np.mean(x))
    if n < 2:
        return {"mean": mean, "ci_low": float("nan"), "ci_high": float("nan"), "n": n}
    half = float(stats.t.ppf(0.5 + level / 2, n - 1) * np.std(x, ddof=1) / np.sqrt(n))
    return {"mean": mean, "ci_low": mean - half, "ci_high": mean + half, "n": n}


def proportion_ci(successes: int, trials: int, level: float = 0.95) -> dict[str, float]:
    """A rate ``successes / trials`` with its Wilson score interval, which stays inside [0, 1]
    and is not degenerate at 0 or ``trials`` successes (a Student-t interval of 0/1 values is
    both: it crosses 0 and has zero width when every run agrees). Keys as ``mean_ci``'s, so a
    rate reads like any other mean; ``successes`` and ``trials`` are the counts."""
    if trials < 0 or not 0 <= successes <= trials:
        raise ValueError(f"proportion_ci needs 0 <= successes <= trials, got {successes} of {trials}")
    if trials == 0:
        return {"mean": float("nan"), "ci_low": float("nan"), "ci_high": float("nan"), "n": 0,
                "successes": 0, "trials": 0}
    low, high = proportion_interval(successes, trials, level, method="wilson")
    low = 0.0 if successes == 0 else max(0.0, low)  # exact there; rounding is not
    high = 1.0 if successes == trials else min(1.0, high)
    return {"mean": successes / trials, "ci_low": low, "ci_high": high,
            "n": int(trials), "successes": int(successes), "trials": int(trials)}


def median_ci(values: Sequence[float], level: float = 0.95) -> dict[str, float]:
    """Median with a distribution-free order-statistic confidence interval (binomial, no
    resampling, so no random draws). ``+inf`` values count as larger than every finite one (a
    right-censored "not reached"), NaN values are dropped. The interval is the narrowest
    ``[x_(k), x_(n-k+1)]`` whose coverage reaches ``level``; below 6 values none does and it
    is ``[min, max]``. ``coverage`` is the interval's actual coverage; ``finite`` and
    ``infinite`` count the values (for a trials-to-criterion metric: the runs that got there and
    those that did not). In metrics.json (strict JSON) an infinite median or bound is written
    as null; ``infinite`` tells it from missing data."""
    x = np.sort(np.asarray(values, dtype=np.float64))
    x = x[~np.isnan(x)]
    n = int(x.size)
    if n == 0:
        return {"median": float("nan"), "median_ci_low": float("nan"), "median_ci_high": float("nan"),
                "coverage": float("nan"), "finite": 0, "infinite": 0}
    k = 1
    while k + 1 <= (n + 1) // 2 and 1.0 - 2.0 * stats.binom.cdf(k, n, 0.5) >= level:
        k += 1
    return {"median": float(np.median(x)), "median_ci_low": float(x[k - 1]), "median_ci_high": float(x[n - k]),
            "coverage": float(1.0 - 2.0 * stats.binom.cdf(k - 1, n, 0.5)), "finite": int(np.isfinite(x).sum()),
            "infinite": int(np.isinf(x).sum())}


# --- one sample against a stated threshold --------------------------------------------------------

def compare_rate(successes: int, trials: int, threshold: float, *, claim: str, level: float = LEVEL) -> Decision:
    """Whether a rate is above (``claim="greater"``) or below (``"less"``) a stated share, by
    Clopper-Pearson's exact ``1 - level`` interval; ``threshold=0`` with ``"greater"`` is "it
    happens at all", which one success shows. The p-value is the exact equal-tailed binomial test
    of ``rate = threshold`` that the interval inverts (None at a threshold of 0 or 1)."""
    interval = proportion_interval(successes, trials, 1.0 - level, method="exact")
    # The equal-tailed exact p-value, the test Clopper-Pearson's interval inverts (binomtest's default
    # two-sided p, by likelihood ordering, can disagree with the interval).
    tails = stats.binom.cdf(successes, trials, threshold), stats.binom.sf(successes - 1, trials, threshold)
    p_value = float(min(1.0, 2.0 * min(tails))) if 0 < threshold < 1 else None
    return compare_by_interval(interval, threshold, claim=claim, statistic=successes / trials, level=level,
                               p_value=p_value,
                               test=f"Clopper-Pearson {1 - level:.0%} interval of {successes}/{trials} "
                                    f"against {threshold:g}")


def compare_mean_to(values: Sequence[float], threshold: float, *, claim: str, level: float = LEVEL) -> Decision:
    """Whether the mean of ``values`` (the finite ones) is above or below ``threshold``, by the
    one-sample t interval at ``1 - level``."""
    x = _finite(values)
    result = stats.ttest_1samp(x, threshold)
    ci = result.confidence_interval(1.0 - level)
    return compare_by_interval((float(ci.low), float(ci.high)), threshold, claim=claim, statistic=float(np.mean(x)),
                               level=level, p_value=float(result.pvalue),
                               test=f"t interval of the mean (n = {x.size}) against {threshold:g}")


def _median_bounds(values: Sequence[float], confidence: float) -> tuple[tuple[float, float], dict[str, float]]:
    """The order-statistic interval of the median for a test at ``confidence``, unbounded when
    too few runs give no interval that reaches it (below 6 at 95 %: ``median_ci``'s [min, max]
    would decide on less coverage than stated, on one run at none)."""
    m = median_ci(values, confidence)
    if not m["coverage"] >= confidence:
        return (-np.inf, np.inf), m
    return (m["median_ci_low"], m["median_ci_high"]), m


def compare_median_to(values: Sequence[float], threshold: float, *, claim: str, level: float = LEVEL) -> Decision:
    """Whether the median of ``values`` is above or below ``threshold``, by its order-statistic
    interval at ``1 - level`` (``+inf``, a run that never got there, ranks above every value;
    too few runs for that coverage leave it undecided)."""
    bounds, m = _median_bounds(values, 1.0 - level)
    return compare_by_interval(bounds, threshold, claim=claim,
                               statistic=m["median"], level=level,
                               test=f"order-statistic interval of the median (n = {m['finite'] + m['infinite']}, "
                                    f"coverage {m['coverage']:.3f}) against {threshold:g}")


def compare_within(interval: tuple[float, float], bounds: tuple[float, float], *, test: str, statistic: float,
                   level: float = LEVEL) -> Decision:
    """Whether a statistic lies inside ``bounds`` (an equivalence claim: "about 2", "the same
    within a margin"), by its ``1 - 2 level`` interval: holds when the interval lies inside,
    fails when it lies wholly outside, undecided when it straddles a bound."""
    (low, high), (lo_bound, hi_bound) = interval, bounds
    inside = lo_bound < low and high < hi_bound
    outside = low > hi_bound or high < lo_bound
    return Decision(_verdict(inside, outside), test, statistic=float(statistic), interval=(float(low), float(high)),
                    level=level, detail={"bounds": [float(lo_bound), float(hi_bound)]})


# --- two medians (censored trials-to-criterion) ----------------------------------------------------

def median_difference_interval(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """An interval of median(a) - median(b) with coverage at least ``level``: each median's
    order-statistic interval at ``1 - (1 - level) / 2`` (Bonferroni: both cover together with
    probability >= ``level``), combined as ``[low_a - high_b, high_a - low_b]``. A bound that
    is ``inf - inf`` (both unbounded: runs never reached the criterion) is unknown and taken
    as the widest, ``-inf`` for the lower and ``+inf`` for the upper; so is every bound of a
    median with too few runs for that coverage (fewer than 7 at 95 %)."""
    each = 1.0 - (1.0 - level) / 2
    (low_a, high_a), _ = _median_bounds(a, each)
    (low_b, high_b), _ = _median_bounds(b, each)
    with np.errstate(invalid="ignore"):
        low, high = low_a - high_b, high_a - low_b
    return (-np.inf if np.isnan(low) else float(low)), (np.inf if np.isnan(high) else float(high))


def _median_difference(a: Sequence[float], b: Sequence[float]) -> float:
    with np.errstate(invalid="ignore"):  # inf - inf: both medians beyond the criterion, NaN
        return float(np.median(_not_nan(a)) - np.median(_not_nan(b)))


def compare_medians(a: Sequence[float], b: Sequence[float], *, claim: str, threshold: float = 0.0,
                    level: float = LEVEL) -> Decision:
    """Whether median(a) - median(b) is above (``claim="greater"``) or below (``"less"``)
    ``threshold`` (0: a difference; ``-margin`` with ``"greater"``: a is not below b by more
    than the margin, a non-inferiority claim), by ``median_difference_interval`` at ``1 - level``."""
    interval = median_difference_interval(a, b, 1.0 - level)
    return compare_by_interval(interval, threshold, claim=claim, statistic=_median_difference(a, b), level=level,
                               test=f"interval of the difference of medians (n = {_not_nan(a).size}, "
                                    f"{_not_nan(b).size}; order statistics, Bonferroni) against {threshold:g}")


def equivalent_medians(a: Sequence[float], b: Sequence[float], *, margin: float, level: float = LEVEL) -> Decision:
    """Whether median(a) and median(b) are the same within ``±margin``: the ``1 - 2 level``
    ``median_difference_interval`` inside the margin (two one-sided tests at ``level``)."""
    if not margin > 0:
        raise ValueError(f"margin must be > 0, got {margin!r}")
    interval = median_difference_interval(a, b, 1.0 - 2 * level)
    decision = compare_within(interval, (-margin, margin), statistic=_median_difference(a, b), level=level,
                              test=f"equivalence of medians within ±{margin:g} (n = {_not_nan(a).size}, "
                                   f"{_not_nan(b).size}; {1 - 2 * level:.0%} order-statistic interval of the difference)")
    return replace(decision, detail={**decision.detail, "margin": margin})


# --- claims of several parts, and what one run shows ---------------------------------------------

def all_of(parts: dict[str, Decision]) -> Decision:
    """A claim that every part holds (each reaching the level, the whole does: an
    intersection-union test): holds when every part holds, fails when any part fails,
    undecided otherwise. Its test, statistic and interval are those of the part that decides
    it (the first failing, else the first undecided, else the weakest: the largest p-value, or
    for interval rules the interval nearest its threshold or bounds)."""
    if not parts:
        raise ValueError("all_of needs at least one part")
    verdicts = [d.verdict for d in parts.values()]
    verdict = "fails" if "fails" in verdicts else "undecided" if "undecided" in verdicts else "holds"
    if verdict == "holds":
        name = min(parts, key=lambda k: _strength(parts[k]))
    else:
        name = next(k for k, d in parts.items() if d.verdict == verdict)
    decisive = parts[name]
    return Decision(verdict, f"each of {len(parts)} ({name}: {decisive.test})", statistic=decisive.statistic,
                    p_value=decisive.p_value, interval=decisive.interval, level=decisive.level,
                    detail={"parts": {k: d.as_dict() for k, d in parts.items()}})


def any_of(parts: dict[str, Decision]) -> Decision:
    """A claim that some part holds ("a dynamic policy beats every reactive one"), each part
    decided at the claim's level divided by the number of parts (Bonferroni: the caller passes
    ``level=LEVEL / len(parts)`` to each, so that choosing the best part costs nothing): holds
    when any part holds, fails when every part fails, undecided otherwise."""
    if not parts:
        raise ValueError("any_of needs at least one part")
    verdicts = [d.verdict for d in parts.values()]
    verdict = "holds" if "holds" in verdicts else "fails" if set(verdicts) == {"fails"} else "undecided"
    if verdict == "fails":
        name = max(parts, key=lambda k: _strength(parts[k]))
    else:
        name = next(k for k, d in parts.items() if d.verdict == verdict)
    decisive = parts[name]
    return Decision(verdict, f"any of {len(parts)}, Bonferroni ({name}: {decisive.test})",
                    statistic=decisive.statistic, p_value=decisive.p_value, interval=decisive.interval,
                    level=decisive.level * len(parts), detail={"parts": {k: d.as_dict() for k, d in parts.items()}})


def _strength(decision: Decision) -> float:
    """How clearly a decision is decided: minus its p-value, or its interval's distance from the
    threshold or bounds (for ranking parts of one claim, which share a kind of rule)."""
    if decision.p_value is not None:
        return -decision.p_value
    if decision.interval is None:
        return 0.0
    low, high = decision.interval
    edges = decision.detail.get("bounds") or [decision.detail.get("threshold", 0.0)]
    return float(min(min(abs(low - e), abs(high - e)) for e in edges))


def observed(shown: bool, *, test: str, statistic: float) -> Decision:
    """An existence claim one run shows ("balanced for over an hour", as the paper's one run did):
    holds when observed; undecided when not, since a run that did not show it does not show that
    none could (and a precondition not met leaves a claim untested, not false). ``test`` says
    what was observed."""
    return Decision("holds" if shown else "undecided", f"observed: {test}", statistic=float(statistic), level=0.0)


def _not_nan(values: Sequence[float]) -> np.ndarray:
    x = np.asarray(values, dtype=np.float64)
    return x[~np.isnan(x)]
