"""The cartpole-q-noise experiment (experiments/cartpole_q_noise.py) and the exact policy
improvement it measures the first evaluation against (experiments/_cartpole.py): the
improvement is policy iteration's (it converges to the Riccati gain), and the claims are
computed from the records, fail where they should and are undecided where the records cannot
tell. The quick scale is checked against golden curves (test_golden.py)."""

from __future__ import annotations

import importlib

import numpy as np

from lab.experts import lqr
from lab.harness import Records, get_experiment

EXPERIMENT = get_experiment("cartpole-q-noise")
noise = importlib.import_module("lab_experiments.cartpole_q_noise")
learning_trial = importlib.import_module("lab_experiments._cartpole")


def test_exact_improvement_is_policy_iteration():
    # Scalar case by hand: P = (Q + K^2 R) / (1 - (A - B K)^2), K1 = B P A / (R + B^2 P).
    A, B, Q, R, K = (np.array([[v]]) for v in (1.1, 1.0, 1.0, 1.0, 0.5))
    P = 1.25 / (1 - 0.6**2)
    assert np.isclose(learning_trial.exact_improvement(A, B, Q, R, K)[0, 0], P * 1.1 / (1 + P))
    # Iterated from a stabilising gain on a random 4-state system, it reaches the Riccati gain.
    rng = np.random.default_rng(0)
    A = np.eye(4) + 0.1 * rng.standard_normal((4, 4))
    B = rng.standard_normal((4, 1))
    Q, R = np.eye(4), np.eye(1)
    optimal = lqr(A, B, Q, R, discrete=True).K
    K = lqr(A, B, 10 * Q, R, discrete=True).K  # stabilising, not optimal
    assert np.linalg.norm(K - optimal) > 0.1 * np.linalg.norm(optimal)
    for _ in range(10):
        K = learning_trial.exact_improvement(A, B, Q, R, K)
    assert np.allclose(K, optimal, rtol=1e-8, atol=1e-10)


def _rows(rls_process_error: float, lstd_sensor_error: float):
    rows = []
    for condition in EXPERIMENT.conditions:
        for seed in range(8):  # two medians' 97.5 % order-statistic intervals need at least 7 runs each
            error = 0.01 + 0.001 * seed
            if condition.kind == "process" and condition.estimator == "rls":
                error = rls_process_error + 0.001 * seed
            if condition.kind == "sensor" and condition.estimator == "lstd":
                error = lstd_sensor_error + 0.001 * seed
            rows.append({"status": "ok", "condition": condition.name, "seed": seed, "curves": {"gain_error": [0.7, 0.1]},
                         "metrics": {"first_improvement_error": error, "dropped": 0.0, "pi_steps_to_5pct": 1.0,
                                     "final_gain_error": 0.01}})
    return rows


def test_claims_are_computed_from_the_records_and_can_fail():
    def verdicts(rls_process_error, lstd_sensor_error):
        records = Records(EXPERIMENT, _rows(rls_process_error, lstd_sensor_error))
        return {c.id: c.evaluate(records)["verdict"] for c in EXPERIMENT.claims}

    assert set(verdicts(0.5, 0.5).values()) == {"holds"}
    # Noise that biases nothing: the high-noise errors equal the reference, and no bias claim is decided.
    unbiased = verdicts(0.01, 0.01)
    assert set(unbiased.values()) == {"undecided"}, unbiased
    # Noise that lowers the error: every bias claim fails.
    lowered = verdicts(0.001, 0.001)
    assert set(lowered.values()) == {"fails"}, lowered
    records = Records(EXPERIMENT, _rows(0.5, 0.5))
    cell = EXPERIMENT.aggregates(records)["map"]["rls"]["process"]["0.4"]
    assert cell["one_shot_fraction"] == 1.0 and np.isclose(cell["first_improvement_error"]["median"], 0.5035)
