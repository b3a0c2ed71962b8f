"""The swingup-critic-ceiling experiment (experiments/swingup_critic_ceiling.py): V*'s noisy
greedy policy still swings the pendulum up (so its trials show the critic near-optimal
behaviour), and the claims are computed from the records, fail where they should and are
undecided where the records cannot tell. The quick scale is checked against golden curves
(test_golden.py)."""

from __future__ import annotations

import importlib

import numpy as np

import lab
from lab.harness import Records, get_experiment
from lab.rollout import rollout

EXPERIMENT = get_experiment("swingup-critic-ceiling")
ceiling = importlib.import_module("lab_experiments.swingup_critic_ceiling")
swingup = importlib.import_module("lab_experiments._swingup")


def test_noisy_greedy_behaviour_swings_up_and_stays_mostly_up():
    env = lab.make("pendulum", max_episode_steps=10 * 60)
    policy = ceiling.NoisyGreedy(seed=0, dt=env.unwrapped.dt)
    trajectory = rollout(env, policy, steps=10 * 60, seed=1)
    # Noise-free, V*'s greedy policy is up 58 of 60 s; with the learner's exploration it is still
    # up most of the time after its 2 s swing-up (a learner far from V* is up ~0-20 s of 60 s early on).
    assert swingup.time_up(trajectory.states[:, 0], env.unwrapped.dt) > 6.0  # measured 8.4 of 10 s
    assert np.all(np.abs(trajectory.actions) <= 5.0 + 1e-12)


def _rows(learner_grid: float, shadow_visited: float):
    rows = []
    for seed in range(6):
        jitter = 0.001 * seed
        common = {"critic_error_visited_final": 0.3 + jitter, "critic_coverage_final": 0.9, "critic_fields_final": 50.0}
        rows.append({"status": "ok", "condition": "learner", "seed": seed, "curves": {},
                     "metrics": {**common, "critic_error_grid_final": learner_grid + jitter,
                                 "shadow_error_grid_final": 0.2 + jitter, "shadow_error_visited_final":
                                 shadow_visited + 1.5 * jitter, "time_up_final": 10.0}})
        for condition in ("supervised_region", "optimal_behaviour"):
            rows.append({"status": "ok", "condition": condition, "seed": seed, "curves": {},
                         "metrics": {**common, "critic_error_grid_final": 0.05 + 2 * jitter}})
    return rows


def test_claims_are_computed_from_the_records_and_can_fail():
    def verdicts(learner_grid, shadow_visited):
        records = Records(EXPERIMENT, _rows(learner_grid, shadow_visited))
        return {c.id: c.evaluate(records)["verdict"] for c in EXPERIMENT.claims}

    assert set(verdicts(0.45, 0.02).values()) == {"holds"}
    assert set(verdicts(0.01, 0.5).values()) == {"fails"}  # the learner's critic the closer to V*
    assert set(verdicts(0.0525, 0.29875).values()) == {"undecided"}  # no difference on average
