"""HSE-PSR dynamic policies (lab.learners.policy_id.hsepsr) against every other learner.

- A stateful nonlinear policy: a hidden mode switched by the observations with hysteresis
  (it flips to +1 when o > 1 and to -1 when o < -1, and keeps its value in between), and an
  action that is the mode plus a nonlinear reaction to the observation plus noise:
  ``a = m + 0.8 sin(2 o) + N(0, 1)``. A single previous action reveals the mode only weakly
  (noise 1 vs mode +-1), so a reactive policy cannot know it; a linear filter can average past
  actions but cannot represent sin(2 o) or the threshold. HSE-PSR must beat ridge, kernel
  regression and N4SID on held-out data (000's slotcar protocol: first half train, second
  half test; paper metric: expected vs demonstrated action).
- A purely reactive linear policy: ridge regression is as good as anything (no learner wins
  for free).
"""

from __future__ import annotations

import numpy as np
import pytest

from lab.data import Trajectory
from lab.learners.policy_id.evaluation import compare_learners
from lab.learners.policy_id.hsepsr import HSEPSRPolicy, RFFProjection
from lab.learners.policy_id.n4sid import N4SIDPolicy
from lab.learners.policy_id.reactive import KernelPolicy, MeanPolicy, RidgePolicy

THETA, NOISE = 1.0, 1.0


def hysteresis_policy(T: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Observations (AR(1), rho 0.95, unit variance), actions and the hidden mode."""
    rng = np.random.default_rng(seed)
    o, a, m = np.zeros(T), np.zeros(T), np.zeros(T)
    x, mode = 0.0, 1.0
    for t in range(T):
        o[t] = x
        mode = 1.0 if x > THETA else (-1.0 if x < -THETA else mode)
        m[t] = mode
        a[t] = mode + 0.8 * np.sin(2 * x) + NOISE * rng.standard_normal()
        x = 0.95 * x + np.sqrt(1 - 0.95**2) * rng.standard_normal()
    return o[:, None], a[:, None], m


def bayes_filter(o: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The optimal expected action, knowing the policy: exact belief over the mode."""
    belief, out = 0.5, np.zeros(len(o))
    for t in range(len(o)):
        belief = 1.0 if o[t] > THETA else (0.0 if o[t] < -THETA else belief)
        reaction = 0.8 * np.sin(2 * o[t])
        out[t] = 2 * belief - 1 + reaction
        up = np.exp(-((a[t] - reaction - 1) ** 2) / (2 * NOISE**2))
        down = np.exp(-((a[t] - reaction + 1) ** 2) / (2 * NOISE**2))
        belief = belief * up / (belief * up + (1 - belief) * down)
    return out


def split(o: np.ndarray, a: np.ndarray) -> tuple[Trajectory, Trajectory]:
    half = len(o) // 2
    t = np.arange(len(o)) * 0.1
    return (Trajectory(t=t[:half], observations=o[:half], actions=a[:half]),
            Trajectory(t=t[half:], observations=o[half:], actions=a[half:]))


def learners() -> dict[str, object]:
    # Defaults, with "auto" where the learner has it (chosen on the training half only).
    return {"mean": MeanPolicy(), "ridge": RidgePolicy(alpha="auto"), "kernel": KernelPolicy(alpha="auto"),
            "n4sid": N4SIDPolicy(), "hsepsr": HSEPSRPolicy()}


@pytest.fixture(scope="module")
def stateful_results():
    results = []
    for seed in (0, 1):
        o, a, _ = hysteresis_policy(5000, seed)
        train, test = split(o, a)
        table = compare_learners(learners(), train, test)
        optimal = float(np.sqrt(np.mean((bayes_filter(o[2500:, 0], a[2500:, 0]) - a[2500:, 0]) ** 2)))
        results.append(({name: row["rmse"] for name, row in table.items()}, optimal))
    return results


def test_hsepsr_beats_reactive_and_linear_learners_on_a_stateful_nonlinear_policy(stateful_results):
    for rmse, optimal in stateful_results:
        best_other = min(rmse[name] for name in ("ridge", "kernel", "n4sid"))
        # Measured: 1.129 vs kernel 1.157 (seed 0), 1.099 vs N4SID 1.150 (seed 1); Bayes 1.015, 1.001.
        # HSE-PSR's edge is a few per cent (2.4 and 4.4 %), so the test asks only that it is
        # ahead; that it is near the Bayes filter is the stronger check below.
        assert rmse["hsepsr"] < best_other, rmse
        assert rmse["hsepsr"] < 0.7 * rmse["mean"], rmse
        assert optimal <= rmse["hsepsr"] < 1.15 * optimal, (rmse, optimal)  # near the Bayes filter


def test_ridge_is_as_good_as_anything_on_a_reactive_linear_policy():
    rng = np.random.default_rng(5)
    o, x = np.zeros((5000, 2)), np.zeros(2)
    for t in range(5000):
        o[t] = x
        x = 0.9 * x + np.sqrt(1 - 0.81) * rng.standard_normal(2)
    a = o @ np.array([[1.0], [-0.5]]) + 0.3 * rng.standard_normal((5000, 1))
    train, test = split(o, a)
    rmse = {name: row["rmse"] for name, row in compare_learners(learners(), train, test).items()}
    for name in ("kernel", "n4sid", "hsepsr"):
        assert rmse["ridge"] <= 1.005 * rmse[name], rmse
    assert rmse["ridge"] < 1.01 * 0.3, rmse  # at the noise floor


def test_state_is_low_dimensional_and_normalised():
    o, a, _ = hysteresis_policy(2000, 3)
    train, test = split(o, a)
    policy = HSEPSRPolicy().fit(train)
    # The rule: directions of the predicted future at >= state_tol of the largest (measured: 4
    # of 10 here, relative singular values 1, 0.19, 0.11, 0.10 | 0.09, ...).
    sv = policy.state_singular_values_ / policy.state_singular_values_[0]
    assert 1 <= policy.state_dim_ < policy.state_dim
    assert np.all(sv[: policy.state_dim_] >= policy.state_tol) and sv[policy.state_dim_] < policy.state_tol
    policy.reset()
    for obs, act in zip(test.observations[:200], test.actions[:200]):
        policy.act(obs)
        policy.observe(act)
        assert policy.state_[0] == 1.0
        assert np.all(policy.state_[1:] >= policy.state_low_) and np.all(policy.state_[1:] <= policy.state_high_)


def test_conditional_kernel_bayes_rule_joint_futures_and_refinement_predict_the_stateful_policy():
    """The variants learn the hysteresis policy as the default does, and the refinement rounds
    (data aggregation of the filtered states) are what make it: without them the filter is
    worse. Measured held-out RMSE over the mean policy's, seeds 4/5/6: default 0.70/0.69/0.80,
    conditional KBR 0.70/0.70/0.69, joint futures 0.69/0.68/0.66, no refinement 1.28/0.93/0.88."""
    for seed in (4, 5, 6):
        o, a, _ = hysteresis_policy(1200, seed)
        train, test = split(o, a)
        mean = np.sqrt(np.mean((MeanPolicy().fit(train).predict_actions(test) - test.actions) ** 2))

        def ratio(**kwargs):
            predicted = HSEPSRPolicy(n_rff=100, **kwargs).fit(train).predict_actions(test)
            return float(np.sqrt(np.mean((predicted - test.actions) ** 2)) / mean)

        default = ratio()
        for kwargs in (dict(kbr="conditional"), dict(future="joint")):
            assert ratio(**kwargs) < 0.85, (seed, kwargs)
        assert default < 0.85 and ratio(refine=0) > 1.05 * default, seed


def test_random_fourier_projection_keeps_the_leading_directions():
    rng = np.random.default_rng(0)
    X = rng.standard_normal((3000, 2)) * [3.0, 0.1]  # one direction dominates
    features = RFFProjection(300, 5, 1.0, np.random.default_rng(1)).fit(X)
    Z = features(X)
    assert Z.shape == (3000, 6) and np.all(Z[:, 0] == 1.0)
    np.testing.assert_allclose(Z[:, 1:].mean(0), 0.0, atol=1e-10)  # centred
    variances = Z[:, 1:].var(0)
    assert np.all(np.diff(variances) <= 1e-12)  # ordered, largest first
    np.testing.assert_allclose(variances, features.variances_, rtol=1e-6)
    # The first direction is a smooth function of the dominant input coordinate.
    assert abs(np.corrcoef(Z[:, 1], X[:, 0])[0, 1]) > 0.8 or abs(np.corrcoef(Z[:, 1], X[:, 0] ** 2)[0, 1]) > 0.8


def test_cross_validation_shares_the_features_within_a_fold_and_fits_the_same_model(monkeypatch):
    """The random-feature maps and features do not depend on the penalties: the candidates of
    one fold share them (once per fold, not once per candidate), bit for bit as if each had
    computed its own."""
    o, a, _ = hysteresis_policy(1200, 3)
    train, test = split(o, a)
    calls = []
    features = HSEPSRPolicy._features
    monkeypatch.setattr(HSEPSRPolicy, "_features", lambda self, *args: calls.append(1) or features(self, *args))
    shared = HSEPSRPolicy(ridge="auto", kbr_reg="auto", n_rff=100, seed=2).fit(train)
    assert len(calls) == 5 + 1  # one per fold of the 9 candidates, and the final fit
    fit = HSEPSRPolicy._fit

    def without_cache(self, sequences, params):
        self._fit_cache = None  # what the fit sees outside cross-validation
        return fit(self, sequences, params)

    monkeypatch.setattr(HSEPSRPolicy, "_fit", without_cache)
    calls.clear()
    alone = HSEPSRPolicy(ridge="auto", kbr_reg="auto", n_rff=100, seed=2).fit(train)
    assert len(calls) == 5 * 9 + 1
    assert alone.chosen_params_ == shared.chosen_params_
    assert np.array_equal(alone.predict_actions(test), shared.predict_actions(test))
