"""The tests a claim is decided by, each on ``scipy.stats`` (no distribution written by hand),
each returning a ``Decision``: the verdict at a stated level, the test's name, its statistic,
and its p-value or interval.

A claim's data can decide it or not: ``holds`` and ``fails`` need the test to reject at the
level (the claim's direction for ``holds``, the opposite for ``fails``, where a claim names
one), and anything else is ``undecided``, a third verdict that REPORT.md counts apart; a point
comparison that chance alone could produce (9 of 10 against 10 of 10) is never a verdict.

- two counts: ``compare_counts`` (Barnard's exact test of two binomial proportions; Fisher's
  on request), and ``proportion_interval`` (Wilson's score interval, or Clopper-Pearson's);
- two means: ``compare_means`` (Welch's interval of the difference, or a paired one);
- "no difference": ``equivalent_means`` (two one-sided tests within a stated margin, in the
  claim's units);
- medians, ratios and rank correlations: ``bootstrap_interval`` (seeded, BCa) and
  ``compare_by_interval`` (an interval's position against a threshold).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy import stats

__all__ = ["Decision", "VERDICTS", "bootstrap_interval", "compare_by_interval", "compare_counts", "compare_means",
           "equivalent_means", "proportion_interval"]

VERDICTS = ("holds", "fails", "undecided")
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
    unlike (``"different"``) the second ``k2/n2``: an exact test of the 2x2 table at ``level``.
    A directional claim fails when the opposite one-sided test rejects; otherwise it is
    undecided. Barnard's test (unconditional, more powerful for small counts) by default;
    ``test="fisher"`` for Fisher's."""
    table = [[int(k1), int(n1) - int(k1)], [int(k2), int(n2) - int(k2)]]
    if min(table[0] + table[1]) < 0:
        raise ValueError(f"counts must satisfy 0 <= k <= n, got {k1}/{n1} and {k2}/{n2}")

    def p(alternative: str) -> float:
        if test == "barnard":
            return float(stats.barnard_exact(table, alternative=alternative).pvalue)
        if test == "fisher":
            return float(stats.fisher_exact(table, alternative=alternative)[1])
        raise ValueError(f"test must be 'barnard' or 'fisher', got {test!r}")

    rate1, rate2 = k1 / n1, k2 / n2
    name = f"{'Barnard' if test == 'barnard' else 'Fisher'}'s exact test, {k1}/{n1} vs {k2}/{n2}"
    if claim == "different":
        p_value = p("two-sided")
        verdict = "holds" if p_value < level else "undecided"
    elif claim in ("greater", "less"):
        opposite = "less" if claim == "greater" else "greater"
        p_value, p_against = p(claim), p(opposite)
        verdict = _verdict(p_value < level, p_against < level)
    else:
        raise ValueError(f"claim must be 'greater', 'less' or 'different', got {claim!r}")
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
    low, high = float(ci.low), float(ci.high)
    if claim not in ("greater", "less"):
        raise ValueError(f"claim must be 'greater' or 'less', got {claim!r}")
    above, below = low > 0, high < 0
    verdict = _verdict(above if claim == "greater" else below, below if claim == "greater" else above)
    return Decision(verdict, name, statistic=float(np.mean(a - b) if paired else np.mean(a) - np.mean(b)),
                    p_value=float(result.pvalue), interval=(low, high), level=level)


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
    result = stats.bootstrap(samples, statistic, paired=paired, vectorized=False, n_resamples=n_resamples,
                             confidence_level=level, method=method, rng=np.random.default_rng(seed))
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def compare_by_interval(interval: tuple[float, float], threshold: float, *, claim: str, test: str, statistic: float,
                        level: float = LEVEL) -> Decision:
    """Whether a statistic is above (``claim="greater"``) or below (``"less"``) ``threshold``,
    by its two-sided ``1 - level`` interval: holds when the interval lies wholly on the
    claim's side, fails when it lies wholly on the other, undecided when it holds the threshold."""
    low, high = interval
    if claim not in ("greater", "less"):
        raise ValueError(f"claim must be 'greater' or 'less', got {claim!r}")
    above, below = low > threshold, high < threshold
    verdict = _verdict(above if claim == "greater" else below, below if claim == "greater" else above)
    return Decision(verdict, test, statistic=float(statistic), interval=(float(low), float(high)), level=level,
                    detail={"threshold": threshold})


def _finite(values: Sequence[float]) -> np.ndarray:
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size < 2:
        raise ValueError(f"a comparison of means needs at least 2 finite values, got {x.size}")
    return x


def _pairs(a: Sequence[float], b: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of ``a`` and ``b`` (run by run) where both are finite."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"a paired comparison needs as many values in a as in b, got {a.size} and {b.size}")
    keep = np.isfinite(a) & np.isfinite(b)
    if keep.sum() < 2:
        raise ValueError(f"a paired comparison needs at least 2 finite pairs, got {int(keep.sum())}")
    return a[keep], b[keep]
