"""Checking what an RFWR is given (hyperparameters, samples, query points): each check raises
a ``ValueError`` naming the argument and, for arrays, the first offending index."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np


def positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive int, got {value!r}")
    return int(value)


def check_open_unit(value: Any, name: str, *, upper_closed: bool) -> None:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    ok = ok and 0 < value and (value <= 1 if upper_closed else value < 1)
    if not ok:
        raise ValueError(f"{name} must be in (0, 1{']' if upper_closed else ')'}, got {value!r}")


def check_nonneg(value: Any, name: str) -> None:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


def float_array(value: Any, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}") from None


def _first_bad(a: np.ndarray) -> Iterator[str]:
    if np.isfinite(a).all():  # the common case, without argwhere's cost
        return
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        yield ", ".join(str(i) for i in bad[0])


def finite_vector(value: Any, name: str, size: int) -> np.ndarray:
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,):
        # The learners' own per-step calls: a scalar loop is cheaper than NumPy's for a few entries.
        if all(map(math.isfinite, value.tolist())):
            return value
    a = float_array(value, name)
    if a.ndim == 0 and size == 1:
        a = a.reshape(1)
    if a.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {a.shape}")
    for index in _first_bad(a):
        raise ValueError(f"{name}[{index}] is not finite ({a[int(index)]})")
    return a


def finite_matrix(value: Any, name: str, cols: int, *, allow_1d: bool = False) -> np.ndarray:
    a = float_array(value, name)
    if allow_1d and a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[1] != cols:
        raise ValueError(f"{name} must have shape (N, {cols}){' or (N,)' if allow_1d else ''}, got {a.shape}")
    for index in _first_bad(a):
        r, c = (int(i) for i in index.split(", "))
        raise ValueError(f"{name}[{r}, {c}] is not finite ({a[r, c]})")
    return a
