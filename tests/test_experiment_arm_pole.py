"""The arm-pole experiment's pieces (experiments/arm_pole.py): each run's pole, robot and person;
the demonstration as the robot records it; and the claims computed from records. The whole
experiment at its quick scale is checked against golden curves (test_golden.py)."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lab.domains.arm_pole import constants
from lab.harness import Records, get_experiment

EXPERIMENT = get_experiment("arm-pole")
arm_pole = importlib.import_module("lab_experiments.arm_pole")


def test_runs_cycle_through_the_poles_with_their_own_robot_and_person():
    setups = [arm_pole.run_setup(seed) for seed in range(6)]
    assert [s["pole"] for s in setups[:5]] == list(constants.POLES)
    assert setups[5]["pole"] == setups[0]["pole"]
    assert len({s["robot_seed"] for s in setups}) == 6 and len({s["person_seed"] for s in setups}) == 6


def test_the_demonstration_is_thirty_seconds_as_the_robot_sees_it():
    demo, attempts = arm_pole.demonstration(arm_pole.run_setup(1), 1)
    measurements, commands = demo.observations, demo.actions
    assert measurements.shape == (1800, 4) and commands.shape == (1800, 2) and attempts >= 1
    assert np.all(np.abs(commands) <= constants.MAX_ACCELERATION)
    # (x, theta_x, y, theta_y) of a pole held up near home.
    assert np.abs(measurements[:, [1, 3]]).max() < constants.FAIL_ANGLE
    assert np.abs(measurements[:, [0, 2]]).max() < constants.WORKSPACE_RADIUS


def _record(condition, seed, balance, **metrics):
    target = 60.0
    successes = [t + 1 for t, s in enumerate(balance) if s >= target]
    base = {"first_trial_balanced": float(balance[0] >= target), "balanced_trials": float(len(successes)),
            "trials_to_balance": float(successes[0]) if successes else float("nan"), "first_trial_balance_s": balance[0],
            "hour_balanced_s": float("nan"), "hour_dropped": float("nan")}
    return {"status": "ok", "condition": condition, "seed": seed, "curves": {"balance_s": list(balance)},
            "metrics": {**base, **metrics}}


def test_claims_are_computed_from_the_records():
    rows = []
    for seed in range(4):
        rows.append(_record("demo", seed, [60.0, 60.0, 60.0],
                            **({"hour_balanced_s": 3600.0, "hour_dropped": 0.0} if seed == 0 else {})))
        rows.append(_record("scratch", seed, [1.0] * seed + [60.0] * (3 - seed)))
        rows.append(_record("demo_no_predictor", seed, [0.7, 0.6, 0.8]))
        rows.append(_record("demo_policy_regression", seed, [60.0, 60.0, 60.0] if seed < 2 else [2.0, 2.0, 2.0]))
        rows.append(_record("demo_commanded_u", seed, [60.0] * 3))
    results = {c.id: c.evaluate(Records(EXPERIMENT, rows)) for c in EXPERIMENT.claims}
    verdicts = {k: r["verdict"] for k, r in results.items()}
    # 4 of 4 first trials balanced: the 95 % Clopper-Pearson interval [0.40, 1] holds 0.9.
    assert verdicts["arm_demo_one_trial"] == "undecided"
    # Scratch needs 1, 2, 3 and never within 3 trials (counted as 4): median 2.5, but 4 runs give no interval
    # of the median with 95 % coverage ([1, 4] covers 88 %), so the claim is undecided, not failed.
    assert verdicts["arm_scratch_many_trials"] == "undecided"
    assert results["arm_scratch_many_trials"]["measured"]["median"] == pytest.approx(2.5)
    assert verdicts["arm_hour_long"] == "holds"
    assert verdicts["arm_delay_needs_prediction"] == "holds"  # 60 s against 0.7 s in every run (paired)
    assert verdicts["arm_policy_regression_unreliable"] == "undecided"  # 2 of 4 against 4 of 4: Barnard p = 0.12
    assert verdicts["arm_observed_command_needed"] == "undecided"  # 4 of 4 either way
