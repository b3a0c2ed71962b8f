"""The cart-pole's demonstrator: 001's LQR expert."""

from __future__ import annotations

import numpy as np

from lab.experts.lqr import LQRPolicy, lqr


def lqr_expert(env) -> LQRPolicy:
    """Discrete-time LQR at the control rate on the MJCF linearisation, with 001's Q and R
    (those of the env's config), saturated at the force limit."""
    env = env.unwrapped
    A, B = env.linearize(np.zeros(4), np.zeros(1))
    solution = lqr(A, B, np.asarray(env.config.Q_diag), env.config.R, discrete=True)
    return LQRPolicy(solution.K, action_low=env.action_space.low, action_high=env.action_space.high)
