"""Reactive baselines (lab.learners.policy_id.reactive): mean, ridge and kernel regression from the
current observation and the previous action (and optional lags) to the action."""

from __future__ import annotations

import numpy as np
import pytest

from lab.data import Trajectory
from lab.learners.policy_id.evaluation import expected_action_rmse
from lab.learners.policy_id.reactive import KernelPolicy, MeanPolicy, RidgePolicy, median_bandwidth


def ar_observations(rng: np.random.Generator, T: int, d: int = 2, rho: float = 0.9) -> np.ndarray:
    o, x = np.zeros((T, d)), np.zeros(d)
    for t in range(T):
        o[t] = x
        x = rho * x + np.sqrt(1 - rho**2) * rng.standard_normal(d)
    return o


def traj(o: np.ndarray, a: np.ndarray) -> Trajectory:
    return Trajectory(t=np.arange(len(o)) * 0.1, observations=o, actions=a.reshape(len(o), -1))


def test_mean_policy_predicts_the_training_mean():
    rng = np.random.default_rng(0)
    o, a = rng.standard_normal((100, 3)), rng.standard_normal((100, 2)) + [4.0, -1.0]
    policy = MeanPolicy().fit(traj(o, a))
    np.testing.assert_allclose(policy.act(o[0]), a.mean(0))
    np.testing.assert_allclose(policy.predict_actions(traj(o, a)), np.tile(a.mean(0), (100, 1)))


def test_ridge_recovers_a_noise_free_policy_with_previous_action_and_lags():
    rng = np.random.default_rng(1)
    o = ar_observations(rng, 600)
    a = np.zeros(600)
    for t in range(2, 600):  # depends on o_t, o_{t-2} and a_{t-1}
        a[t] = 1.5 * o[t, 0] - 0.7 * o[t - 2, 1] + 0.5 * a[t - 1]
    train, test = traj(o[:400], a[:400]), traj(o[400:], a[400:])
    exact = RidgePolicy(alpha=1e-9, lags=2).fit(train)
    # From row 3 on the history is complete (rows 0-2 use the padded start).
    err = exact.predict_actions(test)[3:, 0] - a[403:]
    assert np.max(np.abs(err)) < 1e-5
    assert expected_action_rmse(RidgePolicy(alpha=1e-9, lags=0).fit(train), test) > 0.1  # needs the lag
    assert expected_action_rmse(RidgePolicy(alpha=1e-9, lags=2, use_previous_action=False).fit(train), test) > 0.1


def test_start_of_an_episode_uses_the_first_observation_and_the_mean_action():
    rng = np.random.default_rng(2)
    o, a = rng.standard_normal((200, 2)), rng.standard_normal((200, 1))
    policy = RidgePolicy(lags=1).fit(traj(o, a))
    policy.reset()
    manual = policy.act(o[0])
    x = np.concatenate([o[0], o[0], policy.fill_action_, policy.fill_action_])
    np.testing.assert_allclose(manual, (policy.input_scaler_(x[None]) @ policy.coef_ + policy.intercept_)[0])
    np.testing.assert_allclose(policy.fill_action_, a.mean(0))


def test_median_bandwidth():
    points = np.array([[0.0], [1.0], [3.0]])  # pairwise distances 1, 2, 3
    assert median_bandwidth(points, np.random.default_rng(0)) == pytest.approx(2.0)


@pytest.fixture(scope="module")
def nonlinear():
    """A nonlinear reactive policy: a = sin(2 o1) o2 + noise 0.1 (no memory at all)."""
    rng = np.random.default_rng(3)
    o = ar_observations(rng, 3000, rho=0.5)
    a = np.sin(2 * o[:, 0]) * o[:, 1] + 0.1 * rng.standard_normal(3000)
    return traj(o[:1500], a[:1500]), traj(o[1500:], a[1500:])


@pytest.mark.parametrize("kwargs, limit", [
    (dict(approximation="exact"), 0.16),
    (dict(approximation="nystroem", n_components=300), 0.16),
    (dict(approximation="rff", n_components=1000), 0.19),
    (dict(estimator="nadaraya-watson", bandwidth_scale="auto"), 0.25),
])
def test_kernel_regression_fits_a_nonlinear_policy(nonlinear, kwargs, limit):
    train, test = nonlinear
    kernel = KernelPolicy(alpha=1e-2, use_previous_action=False, **kwargs).fit(train)
    rmse = expected_action_rmse(kernel, test)
    ridge = expected_action_rmse(RidgePolicy(use_previous_action=False).fit(train), test)
    assert ridge > 0.6  # the best linear policy misses the product entirely (measured 0.73)
    assert rmse < limit, rmse  # noise floor 0.1; measured 0.143, 0.143, 0.169, 0.209
    assert kernel.method_ == kwargs.get("approximation", "nadaraya-watson")


def test_kernel_approximations_agree_with_the_exact_solution(nonlinear):
    train, test = nonlinear
    exact = KernelPolicy(alpha=1e-2, approximation="exact").fit(train).predict_actions(test)
    nystroem = KernelPolicy(alpha=1e-2, approximation="nystroem", n_components=500).fit(train).predict_actions(test)
    assert np.sqrt(np.mean((nystroem - exact) ** 2)) < 0.02


def test_kernel_chooses_the_solver_from_the_training_size(nonlinear):
    train, _ = nonlinear
    small = KernelPolicy(alpha=1e-2, exact_max_samples=2000).fit(train)
    large = KernelPolicy(alpha=1e-2, exact_max_samples=1000, n_components=200).fit(train)
    assert (small.method_, large.method_) == ("exact", "nystroem")
    assert large.params_["approximation"] == "nystroem"  # the folds of "auto" use it too
    auto = KernelPolicy(alpha="auto", exact_max_samples=1000, n_components=100).fit(train)
    assert auto.method_ == "nystroem" and auto.chosen_params_["alpha"] in KernelPolicy.auto_grids["alpha"]


def test_rbf_kernel_is_its_formula_and_never_exceeds_one():
    """exp(-|x - z|^2 / (2 b^2)) for every row pair (checked against the distances computed
    directly, at a bandwidth other than 1), and at most 1 even where the expanded form's
    rounding makes a coincident pair's squared distance slightly negative (rows of ~1e3)."""
    from lab.learners.policy_id.reactive import rbf_kernel

    rng = np.random.default_rng(0)
    X, Z = rng.normal(size=(7, 3)), rng.normal(size=(5, 3))
    direct = np.exp(-np.sum((X[:, None, :] - Z[None, :, :]) ** 2, axis=2) / (2 * 0.7**2))
    np.testing.assert_allclose(rbf_kernel(X, Z, 0.7), direct, rtol=1e-12, atol=0)
    big = rng.normal(0.0, 1e3, size=(50, 4))
    K = rbf_kernel(big, big, 2.0)
    assert K.max() <= 1.0 and np.allclose(np.diag(K), 1.0, rtol=0, atol=1e-6)


def test_median_bandwidth_is_the_median_distance_between_distinct_rows():
    """The heuristic: the median Euclidean distance over pairs of rows, over a subset of
    ``max_points`` rows drawn without replacement; 1 when no two rows differ. (Rows repeated
    exactly are meant to be left out, but the expanded form |x|^2 + |z|^2 - 2 x.z can leave a
    repeated pair a rounding-sized positive distance that then counts: not tested here.)"""
    from lab.learners.policy_id.reactive import median_bandwidth

    rng = np.random.default_rng(1)
    X = rng.normal(size=(30, 2))

    def direct(rows):
        return float(np.median([np.linalg.norm(a - b) for i, a in enumerate(rows) for b in rows[i + 1:]]))

    assert median_bandwidth(X, np.random.default_rng(0)) == pytest.approx(direct(X), rel=1e-9)
    chosen = X[np.random.default_rng(2).choice(30, size=11, replace=False)]  # 55 pairs: an odd count, one median
    assert median_bandwidth(X, np.random.default_rng(2), max_points=11) == pytest.approx(direct(chosen), rel=1e-9)
    assert median_bandwidth(np.ones((4, 2)), np.random.default_rng(0)) == 1.0  # no distinct pair: the fallback
