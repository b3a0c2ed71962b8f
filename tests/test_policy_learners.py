"""The contract every demonstration learner keeps (docs/architecture.md section 3, scikit-learn style).

Each learner: fit(demos) -> self, no work in __init__, the caller's arrays untouched, same
seed -> same model, clear ValueErrors, predict_actions == the reset/act/observe loop, any
observation and action dimensions, and time-blocked cross-validation for "auto".
"""

from __future__ import annotations

import types

import numpy as np
import pytest

from lab.data import Demonstrations, Trajectory
from lab.learners.policy_id.crossval import choose_hyperparameters, cross_val_score, time_blocked_folds
from lab.learners.policy_id.evaluation import compare_learners, expected_action_rmse, free_run_rmse, normalised_rmse
from lab.learners.policy_id.hsepsr import HSEPSRPolicy
from lab.learners.policy_id.n4sid import N4SIDPolicy
from lab.learners.policy_id.policies import NotFittedError, as_sequences
from lab.learners.policy_id.reactive import KernelPolicy, MeanPolicy, RidgePolicy
from lab.policy import Policy


def make_learners() -> dict[str, object]:
    """Small, fixed-hyperparameter instances (fast) of every learner and variant."""
    return {
        "mean": MeanPolicy(),
        "ridge": RidgePolicy(alpha=1e-3, lags=1),
        "kernel-exact": KernelPolicy(alpha=1e-2, approximation="exact"),
        "kernel-nystroem": KernelPolicy(alpha=1e-2, approximation="nystroem", n_components=50),
        "kernel-rff": KernelPolicy(alpha=1e-2, approximation="rff", n_components=100),
        "kernel-nw": KernelPolicy(estimator="nadaraya-watson", bandwidth_scale=0.3),
        "pbsid": N4SIDPolicy(order=2, horizon=5),
        "n4sid": N4SIDPolicy(order=2, horizon=5, method="n4sid"),
        "hsepsr": HSEPSRPolicy(window=3, n_rff=50, future_dim=10, state_dim=3, input_dim=5, output_dim=3, refine=1),
    }


LEARNERS = list(make_learners())


def dataset(seed: int = 0, T: int = 300, do: int = 3, da: int = 2, n: int = 2) -> list[Trajectory]:
    """Trajectories of a small stable dynamic policy with do-D observations and da-D actions."""
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((da, do))
    trajectories = []
    for i in range(n):
        o = np.zeros((T, do))
        x = np.zeros(do)
        for t in range(T):
            o[t] = x
            x = 0.8 * x + 0.6 * rng.standard_normal(do)
        z = np.zeros((T, da))
        for t in range(1, T):
            z[t] = 0.7 * z[t - 1] + 0.3 * np.tanh(o[t - 1] @ M.T)
        a = z + o @ M.T * 0.5 + 0.1 * rng.standard_normal((T, da))
        trajectories.append(Trajectory(t=np.arange(T) * 0.1, observations=o, actions=a, name=f"demo{i}"))
    return trajectories


def as_demonstrations(trajectories: list[Trajectory]) -> Demonstrations:
    do, da = trajectories[0].observations.shape[1], trajectories[0].actions.shape[1]
    return Demonstrations(trajectories=tuple(trajectories), observation_names=tuple(f"o{i}" for i in range(do)),
                          action_names=tuple(f"a{i}" for i in range(da)), rate_hz=10.0)


@pytest.fixture(scope="module")
def data() -> list[Trajectory]:
    return dataset()


def learned_arrays(learner) -> dict[str, np.ndarray]:
    return {k: v for k, v in vars(learner).items() if k.endswith("_") and isinstance(v, np.ndarray)}


@pytest.mark.parametrize("name", LEARNERS)
def test_fit_returns_self_and_is_a_policy(name, data):
    learner = make_learners()[name]
    assert isinstance(learner, Policy)
    assert vars(learner) == learner.get_params()  # __init__ stores hyperparameters, nothing else
    assert learner.fit(as_demonstrations(data)) is learner
    assert learned_arrays(learner), "fitted attributes end in _"
    assert learner.params_.keys() == learner.get_params().keys()
    action = learner.act(data[0].observations[0])
    assert action.shape == (2,) and action.dtype == np.float64


@pytest.mark.parametrize("name", LEARNERS)
def test_predict_actions_is_the_act_observe_loop(name, data):
    learner = make_learners()[name].fit(data[:1])
    test = data[1]
    predicted = learner.predict_actions(test)
    learner.reset()
    manual = []
    for o, a in zip(test.observations, test.actions):
        manual.append(learner.act(o))
        learner.observe(a)
    assert predicted.shape == test.actions.shape
    np.testing.assert_allclose(predicted, np.array(manual), rtol=1e-9, atol=1e-9)
    # A reset filter starts over: the same trajectory gives the same predictions.
    np.testing.assert_allclose(learner.predict_actions(test), predicted, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", LEARNERS)
def test_fit_does_not_modify_the_callers_arrays(name, data):
    o = np.array(data[0].observations)
    a = np.array(data[0].actions)
    o_before, a_before = o.copy(), a.copy()
    plain = types.SimpleNamespace(observations=o, actions=a)  # writable arrays, no Trajectory copy
    learner = make_learners()[name].fit([plain])
    learner.predict_actions(plain)
    np.testing.assert_array_equal(o, o_before)
    np.testing.assert_array_equal(a, a_before)


@pytest.mark.parametrize("name", LEARNERS)
def test_same_seed_same_model(name, data):
    first = learned_arrays(make_learners()[name].fit(data))
    second = learned_arrays(make_learners()[name].fit(data))
    assert first.keys() == second.keys()
    for key in first:
        np.testing.assert_array_equal(first[key], second[key], err_msg=key)


@pytest.mark.parametrize("name", ["kernel-nystroem", "kernel-rff", "hsepsr"])
def test_different_seed_different_random_features(name, data):
    a = make_learners()[name].fit(data).predict_actions(data[0])
    b = make_learners()[name].clone(seed=1).fit(data).predict_actions(data[0])
    assert not np.allclose(a, b)


@pytest.mark.parametrize("name", LEARNERS)
def test_any_observation_and_action_dimensions(name):
    for do, da in [(1, 1), (6, 1), (2, 3)]:
        trajectories = dataset(seed=3, T=200, do=do, da=da)
        learner = make_learners()[name].fit(trajectories)
        assert learner.predict_actions(trajectories[0]).shape == (200, da)
        with pytest.raises(ValueError, match=rf"observation has shape \({do + 1},\); expected \({do},\)"):
            learner.act(np.zeros(do + 1))


@pytest.mark.parametrize("name", LEARNERS)
def test_bad_inputs_raise_clear_value_errors(name, data):
    learner = make_learners()[name]
    o, a = data[0].observations, data[0].actions
    with pytest.raises(ValueError, match=r"trajectory 1 actions has shape \(300,\)"):
        learner.fit([data[0], types.SimpleNamespace(observations=o, actions=a[:, 0])])
    bad = np.array(o)
    bad[7, 1] = np.nan
    with pytest.raises(ValueError, match=r"trajectory 0 observations\[7, 1\] is nan"):
        learner.fit([types.SimpleNamespace(observations=bad, actions=a)])
    with pytest.raises(ValueError, match=r"trajectory 1 has observations of shape \(300, 3\) but actions of shape \(299, 2\)"):
        learner.fit([data[0], types.SimpleNamespace(observations=o, actions=a[:-1])])
    with pytest.raises(ValueError, match="trajectory 1 has observations"):
        learner.fit([data[0], types.SimpleNamespace(observations=o[:, :2], actions=a)])
    with pytest.raises(ValueError, match="holds no trajectories"):
        learner.fit([])
    with pytest.raises(NotFittedError):
        learner.act(o[0])
    learner.fit(data)
    with pytest.raises(ValueError, match="observation .* expected finite"):
        learner.act(np.array([0.0, np.inf, 0.0]))
    with pytest.raises(ValueError, match=r"action has shape \(3,\); expected \(2,\)"):
        learner.act(o[0])
        learner.observe(np.zeros(3))
    with pytest.raises(ValueError, match=r"this policy was fitted on 3 observation and 2 action columns"):
        learner.predict_actions(types.SimpleNamespace(observations=o[:, :2], actions=a))


@pytest.mark.parametrize("name", ["ridge", "pbsid", "n4sid", "hsepsr"])
def test_trajectory_shorter_than_the_history_raises(name, data):
    learner = make_learners()[name]
    need = learner.min_length_for(learner.get_params())
    short = types.SimpleNamespace(observations=data[0].observations[: need - 1], actions=data[0].actions[: need - 1])
    with pytest.raises(ValueError, match=rf"trajectory 1 has {need - 1} samples; .* needs at least {need}"):
        learner.fit([data[0], short])


def test_hyperparameter_errors_name_the_argument(data):
    with pytest.raises(ValueError, match="alpha must be"):
        RidgePolicy(alpha=-1.0).fit(data)
    with pytest.raises(ValueError, match="lags must be"):
        RidgePolicy(lags=1.5).fit(data)
    with pytest.raises(ValueError, match="estimator must be one of"):
        KernelPolicy(estimator="svm").fit(data)
    with pytest.raises(ValueError, match="method must be one of"):
        N4SIDPolicy(method="moesp").fit(data)
    with pytest.raises(ValueError, match="order must be"):
        N4SIDPolicy(order=0).fit(data)
    with pytest.raises(ValueError, match="kbr must be one of"):
        HSEPSRPolicy(kbr="exact").fit(data)
    with pytest.raises(ValueError, match="targets has 1 arrays"):
        RidgePolicy().fit(data, targets=[data[0].actions])


def test_targets_are_predicted_while_the_filter_sees_the_executed_actions(data):
    # Targets = the executed actions shifted by a constant: the predictions shift with them.
    targets = [t.actions + 3.0 for t in data]
    plain = RidgePolicy().fit(data)
    shifted = RidgePolicy().fit(data, targets=targets)
    np.testing.assert_allclose(shifted.predict_actions(data[0]), plain.predict_actions(data[0]) + 3.0, atol=1e-8)
    for name in ("mean", "pbsid", "hsepsr", "kernel-exact"):
        plain = make_learners()[name].fit(data).predict_actions(data[0])
        shifted = make_learners()[name].fit(data, targets=targets).predict_actions(data[0])
        assert abs(np.mean(shifted - plain) - 3.0) < 0.05, name
    with pytest.raises(ValueError, match="method='pbsid'"):
        N4SIDPolicy(order=2, horizon=5, method="n4sid").fit(data, targets=targets)


def test_time_blocked_folds_cover_each_sample_once_and_keep_a_gap():
    lengths = [50, 30, 20]
    folds = time_blocked_folds(lengths, 4, gap=3)
    held = np.zeros(sum(lengths), int)
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    for train, test in folds:
        test_mask = np.zeros(sum(lengths), bool)
        for i, a, b in test:
            held[offsets[i] + a: offsets[i] + b] += 1
            test_mask[offsets[i] + a: offsets[i] + b] = True
        for i, a, b in train:
            assert not test_mask[offsets[i] + a: offsets[i] + b].any()
            # Every training sample is more than `gap` samples away from the held-out block.
            for j, c, d in test:
                if j == i:
                    assert b <= c - 3 or a >= d + 3
        contiguous = sorted(offsets[i] + a for i, a, _ in test)
        assert contiguous[-1] - contiguous[0] < sum(lengths) / 4 + 1  # one block of time
    np.testing.assert_array_equal(held, 1)
    with pytest.raises(ValueError, match="n_folds must be >= 2"):
        time_blocked_folds(lengths, 1)


def test_auto_hyperparameters_are_chosen_by_cross_validation(data):
    # Noise-free linear policy: the smallest penalty predicts best, and CV must find it.
    rng = np.random.default_rng(0)
    o = rng.standard_normal((400, 3))
    clean = Trajectory(t=np.arange(400) * 0.1, observations=o, actions=o @ np.array([[1.0], [-2.0], [0.5]]))
    ridge = RidgePolicy(alpha="auto", use_previous_action=False).fit([clean])
    assert ridge.chosen_params_ == {"alpha": 1e-6}
    assert ridge.params_["alpha"] == 1e-6 and ridge.alpha == "auto"
    scores = dict((p["alpha"], s) for p, s in ridge.cv_scores_)
    assert scores[1e-6] < scores[1.0]
    seqs = as_sequences([clean])
    assert cross_val_score(RidgePolicy(use_previous_action=False), seqs, {"alpha": 1e-6}) == pytest.approx(scores[1e-6])
    chosen, _ = choose_hyperparameters(RidgePolicy(use_previous_action=False), seqs, {"lags": (0, 3)})
    assert chosen == {"lags": 0}
    # An N4SID order by cross-validation, and a kernel with two "auto" hyperparameters.
    # (The order CV picks is the one its scores rank first: CV on these data ranks, it does not
    # recover a true order; the singular-value criterion "auto" does, tests/test_n4sid.py.)
    by_cv = N4SIDPolicy(order="cv", max_order=3, horizon=5).fit(data)
    scores = {p["order"]: score for p, score in by_cv.cv_scores_}
    assert sorted(scores) == [1, 2, 3] and by_cv.params_["order"] == min(scores, key=scores.get)
    kernel = KernelPolicy(alpha="auto", bandwidth_scale="auto").fit(data)
    assert set(kernel.chosen_params_) == {"alpha", "bandwidth_scale"}
    assert len(kernel.cv_scores_) == 16


def test_evaluation_helpers(data):
    train, test = data[:1], data[1:]
    mean = MeanPolicy().fit(train)
    assert normalised_rmse(mean, train, test) == pytest.approx(1.0)
    ridge = RidgePolicy().fit(train)
    rmse = expected_action_rmse(ridge, test)
    per_channel = expected_action_rmse(ridge, test, per_channel=True)
    assert per_channel.shape == (2,) and rmse == pytest.approx(np.sqrt(np.mean(per_channel**2)))
    table = compare_learners({"mean": MeanPolicy(), "ridge": RidgePolicy()}, train, test)
    assert table["mean"]["normalised_rmse"] == pytest.approx(1.0)
    assert table["ridge"]["normalised_rmse"] < 0.8
    assert table["ridge"]["rmse"] == pytest.approx(rmse)


def test_free_running_error_exposes_copying_the_previous_action():
    """Actions a slow AR(1) process the observations do not drive: the reactive ridge policy
    copies the previous action, so teacher forcing scores it near the innovation (0.1) and
    free-running, where it sees its own outputs, near the actions' own spread (1). With
    actions a function of the current observation only, the two scores agree."""
    rng = np.random.default_rng(3)
    T, phi = 4000, 0.99
    slow = np.zeros((T, 1))
    for t in range(1, T):
        slow[t] = phi * slow[t - 1] + np.sqrt(1 - phi**2) * rng.standard_normal(1)
    observations = rng.standard_normal((T, 2))

    def split(actions):
        return [Trajectory(t=np.arange(T // 2) * 0.01, observations=observations[part], actions=actions[part])
                for part in (slice(0, T // 2), slice(T // 2, T))]

    train, test = split(slow)
    copier = RidgePolicy().fit([train])
    assert expected_action_rmse(copier, [test]) < 0.2 < 0.6 < free_run_rmse(copier, [test])
    train, test = split(observations @ np.array([[1.0], [-0.5]]) + 0.05 * rng.standard_normal((T, 1)))
    reactive = RidgePolicy().fit([train])
    assert free_run_rmse(reactive, [test]) == pytest.approx(expected_action_rmse(reactive, [test]), rel=0.05)
