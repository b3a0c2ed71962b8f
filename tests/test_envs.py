"""Suite-wide environment checks (dm_control style): every registered env passes Gymnasium's
checker, is deterministic under reset(seed), differs across seeds, renders, and refuses bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lab
from tests.conftest import NOISY, random_actions


def _trajectory(env_id: str, seed: int, steps: int = 500) -> np.ndarray:
    env = lab.make(env_id, **NOISY[env_id], max_episode_steps=10_000)
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    for action in random_actions(env, steps, seed=123):
        obs, reward, terminated, truncated, info = env.step(action * 0.2)
        rows.append(np.concatenate([obs, [reward], info["state"], info["executed_action"]]))
        if terminated:
            obs, _ = env.reset()
            rows.append(obs)
    return np.concatenate(rows)


def test_every_env_is_registered_with_lab_and_gymnasium(env_id):
    assert env_id in gym.registry
    assert gym.make(env_id).unwrapped.__class__ is lab.make(env_id).unwrapped.__class__


# The lab's spaces are in physical units (N, N m; unbounded readings under noise) on purpose,
# so Gymnasium's advice to normalise them is expected; everything else must pass.
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")
def test_check_env_passes(env_id):
    for config in ({}, NOISY[env_id]):
        env = lab.make(env_id, **config).unwrapped
        check_env(env, skip_render_check=False)


def test_same_seed_gives_bit_identical_trajectory(env_id):
    a, b = _trajectory(env_id, seed=7), _trajectory(env_id, seed=7)
    assert a.tobytes() == b.tobytes()


def test_different_seed_gives_different_trajectory(env_id):
    assert not np.array_equal(_trajectory(env_id, seed=7), _trajectory(env_id, seed=8))


def test_no_constant_observation(env_id):
    env = lab.make(env_id)
    obs, _ = env.reset(seed=0)
    rows = [obs]
    for action in random_actions(env, 200, seed=1):
        obs, *_ = env.step(action)
        rows.append(obs)
    assert np.all(np.std(rows, axis=0) > 0), "an observation channel never changes"


def test_renders_non_blank_frames_from_every_named_camera(env_id):
    cameras = lab.make(env_id).unwrapped.sim.camera_names
    assert cameras
    for camera in cameras:
        env = lab.make(env_id, render_mode="rgb_array", render_camera=camera, render_width=160, render_height=120)
        env.reset(seed=0)
        frame = env.render()
        env.close()
        assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
        # Not blank: real contrast and many distinct colours, not a cleared buffer.
        assert frame.std() > 10 and len(np.unique(frame.reshape(-1, 3), axis=0)) > 50, camera


def test_render_follows_the_state(env_id):
    env = lab.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for action in random_actions(env, 60, seed=2):
        env.step(action)
    assert np.abs(env.render().astype(int) - first).sum() > 0


def test_unknown_config_field_is_refused(env_id):
    with pytest.raises(TypeError, match="unknown config fields"):
        lab.make(env_id, not_a_field=1)


def test_sensor_noise_on_an_unknown_sensor_is_refused(env_id):
    with pytest.raises(ValueError, match="sensor_noise_std"):
        lab.make(env_id, sensor_noise_std={"nope": 0.1})


def test_reset_from_an_exact_state(env_id):
    env = lab.make(env_id)
    n = len(env.unwrapped.state_names)
    state = np.linspace(0.1, 0.2, n)
    _, info = env.reset(seed=0, options={"state": state})
    np.testing.assert_allclose(info["state"], state)
    with pytest.raises(ValueError, match="state must have shape"):
        env.reset(options={"state": np.zeros(n + 1)})


def test_cartpole_named_accessors_and_failure():
    env = lab.make("cartpole").unwrapped
    env.reset(options={"state": [0.5, -0.1, 0.05, 0.2]})
    assert (env.cart_position(), env.cart_velocity(), env.pole_angle(), env.pole_angular_velocity()) == pytest.approx(
        (0.5, -0.1, 0.05, 0.2)
    )
    _, reward, terminated, _, _ = env.step(np.zeros(1))
    assert reward < 0 and not terminated
    env.reset(options={"state": [0.0, 0.0, 0.3, 0.0]})  # beyond 12 degrees
    assert env.step(np.zeros(1))[2]


def test_pendulum_angle_is_wrapped_and_reward_is_cos_theta():
    env = lab.make("pendulum").unwrapped
    obs, info = env.reset(options={"state": [np.pi - 0.01, 2.0]})  # swings through the bottom
    for _ in range(30):
        obs, reward, terminated, _, info = env.step(np.zeros(1))
        assert -np.pi <= obs[0] < np.pi
        assert reward == pytest.approx(np.cos(info["state"][0]))
        assert not terminated
        assert info["up"] == (abs(info["state"][0]) <= np.pi / 2)
