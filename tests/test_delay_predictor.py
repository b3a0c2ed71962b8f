"""The delayed-state predictor: a Kalman filter on measurements d steps old, rolled forward
through the commands since, recovers the current state of a known linear system."""

from __future__ import annotations

import numpy as np
import pytest

from lab.learners.lqr.delay import DelayedStatePredictor, kalman_gain


def _double_integrator(dt=1 / 60):
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([[dt**2 / 2], [dt]])
    return A, B, np.array([[1.0, 0.0]])


@pytest.mark.parametrize("delay", [0, 3, 7])
def test_predicts_the_current_state_across_the_delay(delay):
    A, B, C = _double_integrator()
    rng = np.random.default_rng(0)
    W, V = np.diag([1e-8, 1e-4]), np.array([[1e-6]])
    predictor = DelayedStatePredictor(A, B, C, W, V, delay)
    x, history, errors, stale = np.array([0.1, -0.2]), [], [], []
    for k in range(600):
        history.append(x.copy())
        y = C @ history[max(0, k - delay)] + 1e-3 * rng.standard_normal(1)
        estimate = predictor.update(y)
        if k > 120:
            errors.append(estimate - x)
            stale.append(history[max(0, k - delay)] - x)
        u = np.array([np.sin(0.05 * k)]) - 2.0 * estimate[:1] - 1.0 * estimate[1:]
        predictor.commanded(u)
        x = A @ x + B @ u + np.array([0.0, 1e-2 * rng.standard_normal()])
    errors = np.array(errors)
    assert np.sqrt((errors**2).mean(axis=0))[0] < 3e-3
    if delay:  # far better than acting on the stale measurement
        assert np.abs(errors[:, 0]).mean() < 0.5 * np.abs(np.array(stale)[:, 0]).mean()


def test_kalman_gain_of_a_scalar_random_walk_matches_its_closed_form():
    # x' = x + w, y = x + v: P solves P = (P + W) V / (P + W + V) at the prior; gain P/(P+V).
    W, V = 0.1, 1.0
    prior = (W + np.sqrt(W**2 + 4 * W * V)) / 2
    assert kalman_gain(np.eye(1), np.eye(1), W * np.eye(1), V * np.eye(1))[0, 0] == pytest.approx(prior / (prior + V))


def test_bad_shapes_and_delays_are_refused():
    A, B, C = _double_integrator()
    with pytest.raises(ValueError, match="delay"):
        DelayedStatePredictor(A, B, C, np.eye(2), np.eye(1), -1)
    with pytest.raises(ValueError, match="A must be"):
        DelayedStatePredictor(np.eye(3), B, C, np.eye(2), np.eye(1), 2)
