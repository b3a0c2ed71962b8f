"""LQR learners: Q-learning and model-based V-learning recover known Riccati gains; RLS is
least squares; the demonstration regressions refuse data that cannot determine them."""

from __future__ import annotations

import control
import numpy as np
import pytest

from lab.data import Trajectory
from lab.learners.lqr.linear_fit import IllConditionedWarning, fit_linear_model, fit_linear_policy, least_squares
from lab.learners.lqr.lqr_q import QLearningLQR
from lab.learners.lqr.lqr_v import ModelBasedVLearningLQR, offline_policy_iteration
from lab.learners.lqr.policy_iteration import riccati_gain
from lab.learners.lqr.quadratic import quadratic_features, symmetric_from_theta
from lab.learners.lqr.rls import RecursiveLeastSquares


@pytest.fixture(scope="module")
def known_problem():
    """A random 3-state, 1-input discrete LQR problem with its exact solution."""
    rng = np.random.default_rng(0)
    A = 0.5 * rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 1))
    Q, R = np.eye(3), 0.5 * np.eye(1)
    K_opt, S, _ = control.dlqr(A, B, Q, R)
    K0 = K_opt + 0.05 * rng.normal(size=K_opt.shape)
    assert np.max(np.abs(np.linalg.eigvals(A - B @ K0))) < 1  # a stabilising start
    return A, B, Q, R, np.asarray(K_opt), np.asarray(S), K0


def _drive(learner, A, B, steps, seed=1):
    """Noise-free plant ``x' = A x + B u`` driven by the learner's commands (with its exploration)."""
    rng = np.random.default_rng(seed)
    learner.reset()
    x = rng.normal(size=A.shape[0])
    for _ in range(steps):
        u = learner.act(x)
        learner.observe(u)
        x = A @ x + B @ u
    return learner


@pytest.mark.parametrize("estimator", ["rls", "lstd"])
def test_q_learning_policy_iteration_converges_to_the_riccati_gain(known_problem, estimator):
    A, B, Q, R, K_opt, _, K0 = known_problem
    learner = QLearningLQR(Q, R, K0, estimator=estimator, exploration_std=1.0, steps_per_iteration=200, seed=1)
    _drive(learner, A, B, steps=200 * 10)
    errors = [np.max(np.abs(it.K - K_opt)) for it in learner.history_]
    assert errors[0] > 1e-2
    assert errors[-1] < 1e-6, errors


def test_model_based_update_is_the_riccati_solution(known_problem):
    A, B, Q, R, K_opt, S, _ = known_problem
    np.testing.assert_allclose(riccati_gain(A, B, S, R, 1.0), K_opt, atol=1e-10)  # Eq. (6) at the DARE solution
    K, H, gains = offline_policy_iteration(A, B, Q, R)  # from H = I, no initial policy
    np.testing.assert_allclose(K, K_opt, atol=1e-9)
    np.testing.assert_allclose(H, S, rtol=1e-9)
    assert len(gains) > 5


def test_offline_policy_iteration_needs_no_stabilising_policy():
    # An open-loop unstable plant, started from H = I (whose greedy gain need not stabilise).
    A = np.array([[1.1, 0.1], [0.0, 1.05]])
    B = np.array([[0.0], [0.1]])
    K, _, _ = offline_policy_iteration(A, B, np.eye(2), np.eye(1))
    np.testing.assert_allclose(K, control.dlqr(A, B, np.eye(2), np.eye(1))[0], atol=1e-8)
    assert np.max(np.abs(np.linalg.eigvals(A - B @ K))) < 1


def test_model_based_v_learning_converges_to_the_riccati_gain(known_problem):
    A, B, Q, R, K_opt, _, K0 = known_problem
    # Exact model, model backups: every phase is an exact policy evaluation (Kleinman's iteration).
    learner = ModelBasedVLearningLQR(Q, R, K0, A, B, model_gram=1e12 * np.eye(4), exploration_std=0.3,
                                     steps_per_iteration=100, seed=1)
    _drive(learner, A, B, steps=100 * 8)
    assert np.max(np.abs(learner.history_[-1].K - K_opt)) < 1e-6


def test_discounting_changes_the_target_consistently(known_problem):
    A, B, Q, R, _, _, K0 = known_problem
    gamma = 0.9
    K_disc = np.asarray(control.dlqr(np.sqrt(gamma) * A, np.sqrt(gamma) * B, Q, R)[0])
    learner = QLearningLQR(Q, R, K0, estimator="lstd", gamma=gamma, exploration_std=1.0, steps_per_iteration=200, seed=2)
    _drive(learner, A, B, steps=200 * 10)
    assert np.max(np.abs(learner.history_[-1].K - K_disc)) < 1e-6
    np.testing.assert_allclose(offline_policy_iteration(A, B, Q, R, gamma=gamma)[0], K_disc, atol=1e-8)


def test_rls_equals_batch_least_squares():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(400, 6)) * np.array([0.1, 0.3, 1, 3, 1, 1])  # unequal scales, as in practice
    Y = X @ rng.normal(size=(6, 2)) + 0.1 * rng.normal(size=(400, 2))
    rls = RecursiveLeastSquares(6, 2, initial_covariance=1e10)
    for x, y in zip(X, Y):
        rls.update(x, y)
    batch = np.linalg.lstsq(X, Y, rcond=None)[0]
    np.testing.assert_allclose(rls.theta, batch, rtol=1e-6, atol=1e-9)


def test_quadratic_features_round_trip():
    rng = np.random.default_rng(4)
    M = rng.normal(size=(5, 5))
    H = M + M.T
    i, j = np.triu_indices(5)
    theta = np.where(i == j, H[i, j], 2 * H[i, j])
    z = rng.normal(size=5)
    assert quadratic_features(z) @ theta == pytest.approx(z @ H @ z)
    np.testing.assert_allclose(symmetric_from_theta(theta, 5), H)


def _trajectory(states, actions):
    T = len(states)
    return Trajectory(t=np.arange(T) / 60, observations=states, actions=actions)


def test_demonstration_regressions_recover_a_known_policy_and_model():
    rng = np.random.default_rng(5)
    A = np.array([[1.0, 0.1], [-0.2, 0.95]])
    B = np.array([[0.0], [0.1]])
    K = np.array([[1.0, 2.0]])
    x, xs, us = rng.normal(size=2), [], []
    for _ in range(300):
        u = -K @ x + 0.3 * rng.normal(size=1)
        xs.append(x)
        us.append(u)
        x = A @ x + B @ u
    demo = _trajectory(np.array(xs), np.array(us))
    K_demo, fit = fit_linear_policy(demo)
    assert np.max(np.abs(K_demo - K)) < 0.2 and fit.n_rows == 300
    A_demo, B_demo, _ = fit_linear_model(demo)
    np.testing.assert_allclose(A_demo, A, atol=1e-10)
    np.testing.assert_allclose(B_demo, B, atol=1e-10)


def test_a_demonstration_too_short_for_the_unknowns_is_refused():
    demo = _trajectory(np.ones((3, 4)) * np.arange(3)[:, None], np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r"3 samples cannot determine 4 unknowns.*too short"):
        fit_linear_policy(demo)
    with pytest.raises(ValueError, match=r"too short"):
        fit_linear_model(demo)


def test_a_demonstration_without_excitation_is_refused_naming_the_direction():
    t = np.arange(100)
    states = np.stack([np.sin(t / 5), 2 * np.sin(t / 5), np.cos(t / 7), np.zeros(100)], axis=1)  # x_dot == 2 x, no theta_dot
    with pytest.raises(ValueError, match=r"rank-deficient.*never excites"):
        fit_linear_policy(_trajectory(states, np.zeros((100, 1))), observation_names=("x", "x_dot", "theta", "theta_dot"))


def test_an_ill_conditioned_demonstration_warns():
    rng = np.random.default_rng(6)
    X = rng.normal(size=(200, 3))
    X[:, 2] = X[:, 0] + 1e-10 * rng.normal(size=200)
    with pytest.warns(IllConditionedWarning, match="ill-conditioned"):
        least_squares(X, rng.normal(size=200), what="test")


def test_learners_validate_their_arguments(known_problem):
    A, B, Q, R, _, _, K0 = known_problem
    with pytest.raises(ValueError, match="estimator"):
        QLearningLQR(Q, R, K0, estimator="magic")
    with pytest.raises(ValueError, match="Q must be"):
        QLearningLQR(np.eye(2), R, K0)
    with pytest.raises(ValueError, match="stabilising initial gain"):
        ModelBasedVLearningLQR(Q, R, None, A, B, planner="td")


def test_v_learning_refines_a_wrong_model_online_and_still_converges(known_problem):
    A, B, Q, R, K_opt, _, K0 = known_problem
    rng = np.random.default_rng(7)
    A_wrong, B_wrong = A + 0.05 * rng.normal(size=A.shape), B * 1.1
    # A weak prior on the wrong model: online RLS on (x, u) -> x' must correct it; exploration
    # makes the closed-loop data identifiable.
    learner = ModelBasedVLearningLQR(Q, R, K0, A_wrong, B_wrong, model_gram=1e-8 * np.eye(4), exploration_std=0.5,
                                     steps_per_iteration=100, seed=3)
    _drive(learner, A, B, steps=100 * 10)
    A_hat, B_hat = learner.model()
    np.testing.assert_allclose(A_hat, A, atol=1e-6)
    np.testing.assert_allclose(B_hat, B, atol=1e-6)
    assert np.max(np.abs(learner.history_[-1].K - K_opt)) < 1e-5


def test_offline_policy_iteration_reports_non_convergence():
    A = np.array([[1.1, 0.1], [0.0, 1.05]])
    with pytest.raises(ValueError, match="did not converge"):
        offline_policy_iteration(A, np.array([[0.0], [0.1]]), np.eye(2), np.eye(1), max_iterations=3)


def test_q_learning_is_the_same_whatever_the_feature_scale(known_problem):
    """The features are scaled to unit size for the estimator and its Q matrix is scaled back:
    a learner given other scales reaches the same Riccati gain, and its Q matrix is the exact
    Q function of the optimal policy, [[Q + A'SA, A'SB], [B'SA, R + B'SB]]."""
    A, B, Q, R, K_opt, S, K0 = known_problem
    learner = QLearningLQR(Q, R, K0, estimator="lstd", exploration_std=1.0, steps_per_iteration=200, seed=1,
                           feature_scale=np.array([3.0, 0.5, 2.0, 1.5]))
    _drive(learner, A, B, steps=200 * 10)
    assert np.max(np.abs(learner.history_[-1].K - K_opt)) < 1e-6
    H = np.block([[Q + A.T @ S @ A, A.T @ S @ B], [B.T @ S @ A, R + B.T @ S @ B]])
    np.testing.assert_allclose(learner.q_matrix(), H, rtol=1e-6, atol=1e-8)
