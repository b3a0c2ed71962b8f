"""The swing-up teacher (001 §2.1's demonstrator) swings up and holds the MJCF pendulum."""

from __future__ import annotations

import numpy as np
import pytest

import lab
from lab.angles import wrap_angle
from lab.domains import make_expert
from lab.domains.pendulum.constants import MAX_TORQUE
from lab.domains.pendulum.experts import DEMONSTRATION_STARTS, plan_swingup, swingup_demonstrations
from lab.rollout import rollout
from tests.conftest import noisy_config

STARTS = DEMONSTRATION_STARTS


@pytest.fixture(scope="module")
def teacher_env():
    env = lab.make("pendulum", **noisy_config("lab/Pendulum-v0"), max_episode_steps=600)
    return env, make_expert("pendulum", env)


@pytest.mark.parametrize("start", STARTS, ids=lambda s: f"theta{s[0]:.2f}_rate{s[1]:.1f}")
def test_teacher_swings_up_and_holds_within_the_torque_limit(teacher_env, start):
    env, teacher = teacher_env
    traj = rollout(env, teacher, steps=600, seed=0, options={"state": list(start)})  # 10 s
    theta = traj.states[:, 0]
    assert np.all(np.abs(traj.actions) <= MAX_TORQUE + 1e-12)
    # It has to pump: the motor cannot lift the pendulum straight up.
    assert np.max(np.abs(traj.actions)) == pytest.approx(MAX_TORQUE)
    up = np.abs(theta) <= np.pi / 2
    first_up = int(np.argmax(np.abs(theta) < 0.1))
    assert 0 < first_up < 6 * 60, "not upright within 6 s"
    assert np.all(up[first_up:]), "fell after reaching the top"
    assert np.max(np.abs(theta[-120:])) < 0.05  # held still at the end


def test_plan_respects_the_limit_and_ends_at_rest_upright():
    plan = plan_swingup((np.pi, 0.0), horizon=4.0)
    assert np.max(np.abs(plan.u)) <= MAX_TORQUE + 1e-6
    np.testing.assert_allclose(plan.x[-1], [0.0, 0.0], atol=1e-6)
    assert plan.K.shape == (len(plan.u), 1, 2)


def test_demonstrations_are_five_successful_60hz_trials_of_theta_rate_torque():
    env = lab.make("pendulum", max_episode_steps=600)
    demos = swingup_demonstrations(env, seconds=8.0)
    assert len(demos.trajectories) == 5 and demos.rate_hz == 60.0
    assert demos.observation_names == ("theta", "theta_dot") and demos.action_names == ("tau",)
    for traj, start in zip(demos.trajectories, STARTS):
        assert traj.T == 8 * 60
        assert abs(wrap_angle(traj.states[0, 0] - start[0])) < 1e-9 and traj.states[0, 1] == pytest.approx(start[1])
        assert np.max(np.abs(wrap_angle(traj.states[-60:, 0]))) < 0.05  # held upright
