"""The swing-up critic's diagnostics against V* (experiments/_critic_diagnostics.py): V* itself
scores perfectly, its negation as badly as can be, and ∇V* is the grid's central difference."""

from __future__ import annotations

import numpy as np
import pytest

import lab.harness  # noqa: F401  (installs lab_experiments)
from lab.data import Trajectory
from lab.domains.pendulum.constants import MAX_TORQUE
from lab_experiments._critic_diagnostics import (GREEDY_DIAGNOSTICS, critic_measures, greedy_measures,
                                                 optimal_gradient, true_value)


class _Critic:
    """V* (times ``sign``) as a critic."""

    def __init__(self, sign: float = 1.0):
        self.sign = sign

    def value(self, x):
        return self.sign * float(true_value()(np.asarray(x)[None, :2])[0])

    def gradient(self, x):
        return self.sign * optimal_gradient(np.asarray(x, dtype=np.float64)[None, :2])[0]


class _Agent:
    u_max, c = MAX_TORQUE, 0.1

    def __init__(self, critic):
        self.critic = critic


def _trajectory(n: int = 400, seed: int = 0) -> Trajectory:
    rng = np.random.default_rng(seed)
    states = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-5.0, 5.0, n)])
    return Trajectory(t=np.arange(n) / 60.0, observations=states, actions=np.zeros((n, 1)), states=states)


def test_the_optimal_value_scores_perfectly_and_its_negation_as_badly_as_can_be():
    trajectory = _trajectory()
    perfect = {name: f(trajectory) for name, f in greedy_measures(_Agent(_Critic())).items()}
    assert list(perfect) == list(GREEDY_DIAGNOSTICS)
    assert perfect == {"greedy_sign_agreement": 1.0, "greedy_action_error": 0.0, "gradient_cosine": 1.0}
    assert critic_measures(_Critic())["critic_error_visited"](trajectory) == pytest.approx(0.0, abs=1e-12)

    opposite = {name: f(trajectory) for name, f in greedy_measures(_Agent(_Critic(-1.0))).items()}
    flat = np.isclose(optimal_gradient(trajectory.states)[:, 1], 0.0)  # where V*'s greedy torque is 0 either way
    assert opposite["greedy_sign_agreement"] == pytest.approx(float(np.mean(flat)))
    assert opposite["gradient_cosine"] == pytest.approx(-1.0 + float(np.mean(np.all(optimal_gradient(
        trajectory.states) == 0, axis=1))))
    assert opposite["greedy_action_error"] > 1.0  # N m: the greedy torques mostly saturate at ±u_max


def test_the_optimal_gradient_is_the_grids_central_difference():
    value = true_value()
    i, j = 40, 120  # a grid node inside the θ̇ range
    node = np.array([[value.theta[i], value.omega[j]]])
    h_theta, h_omega = value.theta[1] - value.theta[0], value.omega[1] - value.omega[0]
    expected = [(value.values[i + 1, j] - value.values[i - 1, j]) / (2 * h_theta),
                (value.values[i, j + 1] - value.values[i, j - 1]) / (2 * h_omega)]
    np.testing.assert_allclose(optimal_gradient(node)[0], expected, rtol=1e-12, atol=1e-12)


class _Uphill:
    """A critic whose gradient is (0, 1) everywhere: its greedy torque is always positive."""

    def gradient(self, x):
        return np.array([0.0, 1.0])


def test_the_greedy_measures_follow_the_trial_they_are_given():
    measures = greedy_measures(_Agent(_Uphill()))
    for seed in (1, 2, 1):  # each trial measured anew (the cache is keyed by the trial's states)
        trajectory = _trajectory(seed=seed)
        positive = float(np.mean(optimal_gradient(trajectory.states)[:, 1] > 0))
        assert measures["greedy_sign_agreement"](trajectory) == pytest.approx(positive)
