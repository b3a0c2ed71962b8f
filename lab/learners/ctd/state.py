"""The state every part of the CTD learner sees: ``(θ, θ̇)`` with θ wrapped to [−π, π).

Not (cos θ, sin θ, θ̇): on RFWR those three inputs vary together along the circle, so each
local model's input covariance is singular across it and its fields would stay untrusted.
Wrapping is consistent because each value is evaluated at its own wrapped state (V is
periodic in truth; only the representation has a seam at ±π), and the model's angle
increment is the wrapped difference. :class:`~lab.learners.ctd.critics.PeriodicRBF` features
(Doya's normalised Gaussian grid) measure angle distances modulo 2π, so a linear critic on
them has no seam at all.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from lab.angles import wrap_angle

__all__ = ["wrap_state"]


def wrap_state(x: ArrayLike) -> np.ndarray:
    """``(θ, θ̇)`` as float64 with θ wrapped to [−π, π)."""
    x = np.array(x, dtype=np.float64).reshape(-1)
    x[0] = wrap_angle(x[0])
    return x
