"""Figures in the form of the papers': learning curves as mean +- 95 % CI bands over seeds,
and bar charts of errors with CIs. Matplotlib's Agg backend: no display needed."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lab.atomic_io import atomic_open  # noqa: E402
from lab.harness.aggregate import Records, mean_ci  # noqa: E402


def _band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over runs and its 95 % t interval, clipped to the range the runs span: with a few
    runs the t interval of a bounded metric (T_up in [0, 60] s) reaches far outside its bounds,
    which says nothing the runs' own spread does not."""
    stats = [mean_ci(curves[:, j]) for j in range(curves.shape[1])]
    mean = np.array([s["mean"] for s in stats])
    low = np.array([s["ci_low"] for s in stats])
    high = np.array([s["ci_high"] for s in stats])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns (runs of unequal length)
        lowest, highest = np.nanmin(curves, axis=0), np.nanmax(curves, axis=0)
    low = np.where(np.isfinite(low), np.maximum(low, lowest), mean)
    high = np.where(np.isfinite(high), np.minimum(high, highest), mean)
    return mean, low, high


def save_figure(fig, path: Path) -> Path:
    """Write ``fig`` to ``path`` atomically (a kill mid-write leaves the old figure or none, never
    a truncated one) in the format its suffix names, and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_open(path, "wb") as file:
            fig.savefig(file, format=path.suffix.lstrip(".") or None)
    finally:
        plt.close(fig)
    return path


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average over ``window`` trials (the papers show smoothed curves)."""
    if window <= 1:
        return values
    kernel = np.ones(window)
    padded = np.concatenate([np.full(window - 1, values[0]), values])
    return np.convolve(padded, kernel / window, mode="valid")


def _chosen(records: Records, conditions: Sequence[str] | None) -> list[str]:
    """The conditions a figure draws: ``conditions``, or every one with records when None. An
    empty choice is refused (a figure titled for some conditions must not show all of them)."""
    if conditions is None:
        return list(records.conditions)
    if not conditions:
        raise ValueError("no condition to draw: none of the conditions asked for has records")
    return list(conditions)


def learning_curves(
    records: Records,
    metric: str,
    path: Path,
    *,
    title: str,
    ylabel: str,
    xlabel: str = "trial",
    conditions: Sequence[str] | None = None,
    x: np.ndarray | None = None,
    hline: float | Mapping[str, float] | None = None,
    smoothing: int = 1,
    logy: bool = False,
) -> Path:
    """One line per condition (``conditions``, default every condition with records): mean over
    seeds with a shaded 95 % CI band (see ``_band``). ``hline``: a reference level drawn dashed,
    or ``{label: level}`` for several, labelled."""
    names = _chosen(records, conditions)
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for condition in names:
        curves = records.curve(condition, metric)
        if smoothing > 1:
            curves = np.array([smooth(c, smoothing) for c in curves])
        mean, low, high = _band(curves)
        xs = np.arange(1, len(mean) + 1) if x is None else x[: len(mean)]  # trial 1 is the first, as in trials_to_*
        ax.plot(xs, mean, label=f"{condition} (n={curves.shape[0]})")
        ax.fill_between(xs, low, high, alpha=0.25)
    references = hline if isinstance(hline, Mapping) else ({} if hline is None else {None: hline})
    for (label, level), style in zip(references.items(), ("--", ":", "-.")):
        ax.axhline(level, color="k", linestyle=style, linewidth=0.8, label=label)
    if logy:
        ax.set_yscale("log")
    ax.set(title=title, xlabel=xlabel, ylabel=ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def ci_error_bars(stats: Sequence[dict]) -> tuple[np.ndarray, np.ndarray]:
    """The means of ``mean_ci`` results and their (2, n) error bars to the 95 % CI's ends
    (none for a single run), as ``Axes.bar(yerr=...)`` takes them."""
    means = np.array([s["mean"] for s in stats])
    err = np.array([[m - s["ci_low"], s["ci_high"] - m] if s["n"] > 1 else [0, 0] for m, s in zip(means, stats)]).T
    return means, err


def bars(
    records: Records,
    metric: str,
    path: Path,
    *,
    title: str,
    ylabel: str,
    conditions: Sequence[str] | None = None,
    logy: bool = False,
) -> Path:
    """One bar per condition: mean over seeds with a 95 % CI error bar."""
    names = _chosen(records, conditions)
    means, err = ci_error_bars([mean_ci(records.metric(c, metric)) for c in names])
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    ax.bar(np.arange(len(names)), means, yerr=err, capsize=4, color="tab:blue", alpha=0.8)
    ax.set_xticks(np.arange(len(names)), names, rotation=20, ha="right")
    if logy:
        ax.set_yscale("log")
    ax.set(title=title, ylabel=ylabel)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return save_figure(fig, path)
