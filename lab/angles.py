"""Angles: the one wrap-around convention of the lab. ``wrap_float`` is plain Python arithmetic
so that the compiled kernels compile this very function with numba (in
``lab.sim.native`` and ``lab.learners.ctd.compiled``) while ``import lab`` loads no numba."""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi


def wrap_float(theta: float) -> float:
    """One Python float wrapped to [-pi, pi), as a Python float: the same IEEE operations as
    ``wrap_angle`` (Python's float ``%`` is NumPy's floor modulo), bit for bit, without the
    array (the env's per-step path)."""
    return (theta + math.pi) % _TWO_PI - math.pi


def wrap_angle(theta):
    """Angle(s) wrapped to [-pi, pi)."""
    if isinstance(theta, float):  # a scalar (np.float64 too): Python's float % is NumPy's, bit for bit
        return np.float64((theta + math.pi) % _TWO_PI - math.pi)
    return (np.asarray(theta) + np.pi) % (2.0 * np.pi) - np.pi
