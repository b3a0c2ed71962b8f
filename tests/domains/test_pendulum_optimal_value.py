"""The swing-up task's optimal value function (lab/domains/pendulum/optimal_value.py): it is a
fixed point of the Bellman backup, converges as the grid is refined, has the values the task
implies, and its greedy policy swings the MJCF pendulum up from hanging and balances it."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

import lab
from lab.domains.pendulum import constants
from lab.domains.pendulum.optimal_value import GreedyPolicy, optimal_value
from lab.rollout import rollout

COARSE, FINE = 151, 301
# Refinement: with the grid spacing halved V* moves by a mean of 0.010 and at most 0.060 (at its
# kinks, where the semi-Lagrangian scheme is first order) over the region the task reaches (of
# V*'s range [-1, 1]); the bounds leave 2x and 1.7x room. A 31-point grid misses both (0.10, 0.24).
MEAN_TOLERANCE, MAX_TOLERANCE = 0.02, 0.1


@functools.cache
def _value(n: int):
    return optimal_value(n_theta=n, n_omega=n)


def _region() -> np.ndarray:
    theta, omega = np.meshgrid(np.linspace(-np.pi, np.pi, 90, endpoint=False), np.linspace(-6.0, 6.0, 61), indexing="ij")
    return np.stack([theta, omega], axis=-1)


def _differences(a, b) -> tuple[float, float]:
    d = np.abs(a(_region()) - b(_region()))
    return float(d.mean()), float(d.max())


def test_refining_the_grid_changes_the_value_within_the_stated_tolerance():
    mean, largest = _differences(_value(COARSE), _value(FINE))
    assert mean < MEAN_TOLERANCE and largest < MAX_TOLERANCE, (mean, largest)
    # The tolerance can fail: a grid ten times coarser is far outside it.
    mean, largest = _differences(optimal_value(n_theta=31, n_omega=31), _value(FINE))
    assert mean > MEAN_TOLERANCE and largest > MAX_TOLERANCE, (mean, largest)


def test_the_value_is_a_fixed_point_with_the_values_the_task_implies():
    value = _value(COARSE)
    assert value.residual <= 1e-6
    assert np.all(value.values <= value.tau) and np.all(value.values >= -value.tau)
    assert value(np.array([0.0, 0.0])) > 0.99 * value.tau  # upright at rest: cos = 1 for ever (|u| holds it)
    # Hanging, the pendulum must pass through cos < 0 for a while to swing up: V* well below the top's.
    assert value(np.array([np.pi, 0.0])) < 0.0
    # The greedy backup from grid states gives back their values (to the iteration's tolerance,
    # 1e-6 per sweep, within 1e-6 gamma / (1 - gamma) ~ 6e-5 of the fixed point).
    greedy = GreedyPolicy(value)
    rng = np.random.default_rng(0)
    for i, j in zip(rng.integers(0, COARSE, 20), rng.integers(5, COARSE - 5, 20)):
        state = np.array([value.theta[i], value.omega[j]])
        assert np.max(greedy.q_values(state)) == pytest.approx(value.values[i, j], abs=1e-4)
    assert abs(greedy.act(np.array([1.0, -2.0]))[0]) <= constants.MAX_TORQUE


def test_the_greedy_policy_swings_up_and_balances_the_mjcf_pendulum():
    env = lab.make("pendulum")
    trajectory = rollout(env, GreedyPolicy(_value(COARSE)), steps=env.unwrapped.config.max_episode_steps, seed=0)
    lo, hi = constants.UP_INTERVAL
    time_up = float(np.mean((trajectory.observations[:, 0] >= lo) & (trajectory.observations[:, 0] <= hi))) * constants.TRIAL_SECONDS
    assert time_up > 45.0, time_up
    # The check can fail: the same values with theta's origin put at the bottom (the convention
    # error a value function could carry) hold the pendulum down.
    flipped = dataclasses.replace(_value(COARSE), values=np.roll(_value(COARSE).values, COARSE // 2, axis=0))
    trajectory = rollout(env, GreedyPolicy(flipped), steps=env.unwrapped.config.max_episode_steps, seed=0)
    assert float(np.mean(np.abs(trajectory.observations[:, 0]) <= hi)) * constants.TRIAL_SECONDS < 10.0


@pytest.mark.parametrize("kwargs, match", [({"n_theta": 4}, "n_theta must be an integer >= 8"),
                                           ({"tau": 0.0}, "tau must be a positive number"),
                                           ({"n_actions": 2.5}, "n_actions must be an integer")])
def test_bad_settings_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        optimal_value(**kwargs)
