"""The pole's analytic dynamics on an accelerating fingertip, 001 Eq. (7) per horizontal axis:

    u m l cos(theta) + theta_dd m l^2 - m g l sin(theta) = 0,   x_dd = u,

for a point mass at l; for the uniform rod of length L the lab's poles are, the same with the
effective length l = I_pivot / (m L / 2) = 2 L / 3. Linearised upright, per axis with state
(x, x_dot, theta, theta_dot) and u the fingertip's acceleration (001: "We omit the 3D extension
of these equations": near upright the two axes decouple).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from lab.domains.arm_pole import constants


def effective_length(pole_length: float) -> float:
    """The pendulum length of a uniform rod pivoted at its end."""
    return 2.0 * pole_length / 3.0


def upright_model(pole_length: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time (A, B) of one axis, state (x, x_dot, theta, theta_dot), upright."""
    l = effective_length(pole_length)
    A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                  [0.0, 0.0, constants.GRAVITY / l, 0.0]])
    B = np.array([[0.0], [1.0], [0.0], [-1.0 / l]])
    return A, B


def discrete_upright_model(pole_length: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``upright_model`` under a zero-order hold of ``dt`` seconds."""
    A, B = upright_model(pole_length)
    block = np.zeros((5, 5))
    block[:4, :4], block[:4, 4:] = A * dt, B * dt
    expm = scipy.linalg.expm(block)
    return expm[:4, :4], expm[:4, 4:]
