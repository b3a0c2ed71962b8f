"""Angles: the one wrap-around convention of the lab."""

from __future__ import annotations

import numpy as np


def wrap_angle(theta):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(theta) + np.pi) % (2.0 * np.pi) - np.pi
