"""The lagged linear policy (lab.learners.lqr.lagged_policy): it finds the time alignment a
teacher's policy has and reproduces the teacher from the features a controller has online."""

from __future__ import annotations

import numpy as np
import pytest

from lab.data import Trajectory
from lab.learners.lqr.lagged_policy import LaggedLinearPolicy


def _teacher_demo(steps=1800, seed=0):
    """A teacher acting on the measurement 2 steps older than the newest and its last command:
    u_k = -3 m_{k-2} + 0.5 u_{k-1} (plus a little noise), with measurements from a random walk."""
    rng = np.random.default_rng(seed)
    m = np.cumsum(0.01 * rng.standard_normal((steps, 2)), axis=0)
    u = np.zeros((steps, 1))
    for k in range(2, steps):
        u[k] = -3.0 * m[k - 2, 0] + 0.5 * u[k - 1] + 1e-3 * rng.standard_normal()
    return m, u


def test_finds_the_teachers_alignment_and_reproduces_it():
    m, u = _teacher_demo()
    policy = LaggedLinearPolicy(dt=1 / 60, lags=(0, 2, 4), past_commands=(0, 1, 3)).fit(Trajectory(t=np.arange(len(m)) / 60, observations=m, actions=u))
    assert (policy.lag_, policy.past_commands_) == (2, 1)
    policy.reset()
    replayed = []
    for k in range(len(m)):
        a = policy.act(m[k])
        replayed.append(a)
        policy.observe(u[k])  # the teacher's command was what was done
    replayed = np.array(replayed)
    assert np.sqrt(np.mean((replayed[10:] - u[10:]) ** 2)) < 0.01 * np.std(u)
    assert np.isfinite(policy.condition_number_)


def test_acting_before_fitting_is_refused():
    with pytest.raises(RuntimeError, match="fit"):
        LaggedLinearPolicy(dt=1 / 60).act(np.zeros(2))
