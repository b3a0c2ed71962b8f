"""The pendulum domain: its MJCF model carries Doya's constants, the analytic dynamics agree
with the compiled model, and the swing-up task wraps the angle and rewards cos theta."""

from __future__ import annotations

import numpy as np
import pytest

import lab
from lab.domains.pendulum import constants as c
from lab.domains.pendulum.dynamics import PendulumDynamics, angular_acceleration
from lab.sim import load_model


def test_pendulum_model_matches_doya():
    model = load_model("pendulum")
    pole = model.body("pole")
    assert model.opt.gravity[2] == pytest.approx(-c.GRAVITY)
    assert pole.mass[0] == pytest.approx(c.MASS)
    assert pole.ipos[2] == pytest.approx(c.LENGTH)
    assert model.joint("hinge").damping[0] == pytest.approx(c.FRICTION)
    assert tuple(model.actuator("torque").ctrlrange) == (-c.MAX_TORQUE, c.MAX_TORQUE)
    # |u| < m g l: the motor cannot hold the pendulum horizontal, so it must pump.
    assert c.MAX_TORQUE < c.MASS * c.GRAVITY * c.LENGTH


def test_analytic_dynamics_match_the_mjcf_model():
    """MuJoCo's acceleration of the compiled pendulum equals the equations' at random states and
    torques (to the 1e-6 kg m^2 the MJCF adds to keep the body valid: 1e-6 relative)."""
    import mujoco

    model = load_model("pendulum")
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(20):
        theta, omega, u = rng.uniform(-np.pi, np.pi), rng.uniform(-8, 8), rng.uniform(-c.MAX_TORQUE, c.MAX_TORQUE)
        data.qpos[0], data.qvel[0], data.ctrl[0] = theta, omega, u
        mujoco.mj_forward(model, data)
        assert data.qacc[0] == pytest.approx(angular_acceleration(theta, omega, u), rel=2e-6, abs=1e-9)


def test_dynamics_model_face():
    model = PendulumDynamics()
    np.testing.assert_allclose(model.predict([np.pi / 2, 1.0], [0.5]), [1.0, -c.FRICTION + c.GRAVITY + 0.5])
    np.testing.assert_allclose(model.jacobian_u([0.0, 0.0], [0.0]), [[0.0], [1.0 / (c.MASS * c.LENGTH**2)]])


def test_pendulum_angle_is_wrapped_and_reward_is_cos_theta():
    env = lab.make("pendulum").unwrapped
    obs, info = env.reset(options={"state": [np.pi - 0.01, 2.0]})  # swings through the bottom
    for _ in range(30):
        obs, reward, terminated, _, info = env.step(np.zeros(1))
        assert -np.pi <= obs[0] < np.pi
        assert reward == pytest.approx(np.cos(info["state"][0]))
        assert not terminated
        assert info["up"] == (abs(info["state"][0]) <= np.pi / 2)


@pytest.mark.parametrize("env_id", ["pendulum", "cartpole"])
def test_a_start_spread_beyond_half_the_circle_is_refused_naming_the_field(env_id):
    lab.make(env_id, initial_angle_spread=np.pi)  # the whole circle: allowed
    with pytest.raises(ValueError, match=r"initial_angle_spread must be an angle from 0 to pi.*got 3\.2"):
        lab.make(env_id, initial_angle_spread=3.2)
