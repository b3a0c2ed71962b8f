"""The lab's one check of a number it is given (env configs, policy learners, RFWR): finite,
an integer where one is needed, within its bounds, and otherwise a ``ValueError`` of one shape
that names the field: ``"{name} must be a finite number > 0, got -1.0"``. A bool is not a
number here (``True`` for a rate is a mistake, not 1)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["check_number"]


def check_number(value: Any, name: str, *, integer: bool = False, lower: float | None = None,
                 upper: float | None = None, lower_open: bool = False, upper_open: bool = False,
                 alternative: str = "") -> None:
    """``value`` is a finite number (an integer with ``integer``) in the interval from
    ``lower`` to ``upper`` (either may be None: unbounded; ``*_open``: the bound itself is
    excluded), else a ValueError naming ``name``; ``alternative`` names what else the field
    accepts (e.g. ``'"auto"'``), for the message only."""
    numeric = (int, np.integer) if integer else (int, float, np.integer, np.floating)
    ok = isinstance(value, numeric) and not isinstance(value, (bool, np.bool_)) and math.isfinite(value)
    if ok and lower is not None:
        ok = value > lower if lower_open else value >= lower
    if ok and upper is not None:
        ok = value < upper if upper_open else value <= upper
    if not ok:
        noun = "an integer" if integer else "a finite number"
        extra = f" or {alternative}" if alternative else ""
        raise ValueError(f"{name} must be {noun}{_condition(lower, upper, lower_open, upper_open)}{extra}, got {value!r}")


def _condition(lower, upper, lower_open: bool, upper_open: bool) -> str:
    if lower is None and upper is None:
        return ""
    if upper is None:
        return f" {'>' if lower_open else '>='} {lower:g}"
    if lower is None:
        return f" {'<' if upper_open else '<='} {upper:g}"
    return f" in {'(' if lower_open else '['}{lower:g}, {upper:g}{')' if upper_open else ']'}"
