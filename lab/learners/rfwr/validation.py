"""Checking what an RFWR is given (hyperparameters, samples, query points): each check raises
a ``ValueError`` naming the argument and, for arrays, the first offending index."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from lab.checks import check_number


def positive_int(value: Any, name: str) -> int:
    check_number(value, name, integer=True, lower=1)
    return int(value)


def check_open_unit(value: Any, name: str, *, upper_closed: bool) -> None:
    check_number(value, name, lower=0, upper=1, lower_open=True, upper_open=not upper_closed)


def check_nonneg(value: Any, name: str) -> None:
    check_number(value, name, lower=0)


def float_array(value: Any, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}") from None


def _first_bad(a: np.ndarray, bound: float | None = None) -> Iterator[str]:
    good = np.isfinite(a) if bound is None else np.abs(a) <= bound  # NaN fails both
    if good.all():  # the common case, without argwhere's cost
        return
    bad = np.argwhere(~good)
    if bad.size:
        yield ", ".join(str(i) for i in bad[0])


def finite_vector(value: Any, name: str, size: int, *, bound: float | None = None) -> np.ndarray:
    """``value`` as a finite float64 ``(size,)`` array; with ``bound``, also ``|entries| <= bound``."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,):
        # The learners' own per-step calls: a scalar loop is cheaper than NumPy's for a few entries.
        entries = value.tolist()
        if all(map(math.isfinite, entries)) and (bound is None or max(map(abs, entries), default=0.0) <= bound):
            return value
    a = float_array(value, name)
    if a.ndim == 0 and size == 1:
        a = a.reshape(1)
    if a.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {a.shape}")
    for index in _first_bad(a, bound):
        raise ValueError(f"{name}[{index}] is {_what(a[int(index)], bound)}")
    return a


def finite_matrix(value: Any, name: str, cols: int, *, allow_1d: bool = False,
                  bound: float | None = None) -> np.ndarray:
    """``value`` as a finite float64 ``(N, cols)`` array (``(N,)`` too with ``allow_1d``); with
    ``bound``, also ``|entries| <= bound``."""
    a = float_array(value, name)
    if allow_1d and a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[1] != cols:
        raise ValueError(f"{name} must have shape (N, {cols}){' or (N,)' if allow_1d else ''}, got {a.shape}")
    for index in _first_bad(a, bound):
        r, c = (int(i) for i in index.split(", "))
        raise ValueError(f"{name}[{r}, {c}] is {_what(a[r, c], bound)}")
    return a


def _what(entry: float, bound: float | None) -> str:
    if not math.isfinite(entry):
        return f"not finite ({entry})"
    return f"{entry:g}, beyond ±{bound:g} (RFWR's statistics square and multiply samples: larger ones could " \
           "overflow them; rescale the data)"
