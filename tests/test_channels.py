"""Observation channels end to end: a tiny camera task (test-only, never in the lab's suite)
gets a Dict space, renders each frame once when due, holds and delays frames, and its
rollouts carry every channel through .npz and Minari bit for bit; datasets remake their env
(config included) through Minari's own recover_environment; plain Gymnasium envs roll out."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env

import lab
from lab.data import equal, from_minari, load_npz, save_npz, to_minari
from lab.envs import Camera, EnvConfig, MujocoEnv, Sensors, Task
from lab.policy import Policy
from lab.rollout import demonstrations_from, rollout

FIXTURE = Path(__file__).parent / "fixtures" / "tiny_camera.xml"


@dataclass(frozen=True)
class TinyCameraConfig(EnvConfig):
    control_rate_hz: float = 20.0
    episode_seconds: float = 2.0
    gains: tuple[float, ...] = (4.0, 1.0)  # a tuple field, to see it survive JSON


class TinyCameraTask(Task):
    """A block on a slider, observed by its encoder pair and two cameras (left at the control
    rate, right at half of it and smaller)."""

    model_name = str(FIXTURE)
    config_class = TinyCameraConfig
    observation_channels = (
        Sensors("block", sensors=("position", "velocity"), labels=("x", "x_dot"), units=("m", "m/s")),
        Camera("left", width=32, height=24),
        Camera("right", width=16, height=12, rate_hz=10.0),
    )
    action_names = ("F",)
    action_units = ("N",)
    state_names = ("x", "x_dot")
    state_index = (0, 1)

    def initial_state(self, rng):
        return np.array([rng.uniform(-0.3, 0.3), 0.0])

    def reward(self, state, action):
        return -float(state[0] ** 2)


class TinyCameraEnv(MujocoEnv):
    task_class = TinyCameraTask


SPEC = EnvSpec(id="lab-test/TinyCamera-v0", entry_point=f"{__name__}:TinyCameraEnv", max_episode_steps=40)


class PushAndHold(Policy):
    """Pushes the block to x = 0.4 with the config's PD gains; sees the Dict observation."""

    def __init__(self, gains):
        self.gains = gains

    def act(self, observation):
        x, x_dot = observation["block"]
        return np.array([np.clip(self.gains[0] * (0.4 - x) - self.gains[1] * x_dot, -5, 5)])


def make_tiny(**overrides) -> gym.Env:
    return gym.make(SPEC, **overrides)


def test_camera_task_has_a_dict_space_of_its_channels_and_passes_check_env():
    env = make_tiny()
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict) and list(space.spaces) == ["block", "left", "right"]
    assert space["block"] == gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
    assert space["left"] == gym.spaces.Box(0, 255, (24, 32, 3), np.uint8)
    assert space["right"].shape == (12, 16, 3)
    obs, _ = env.reset(seed=0)
    assert space.contains(obs) and obs["left"].std() > 5  # a real picture, not a cleared buffer
    for _ in range(10):
        moved, *_ = env.step(np.array([5.0]))
    assert np.abs(moved["left"].astype(int) - obs["left"]).sum() > 0  # the frame follows the block
    base = env.unwrapped
    assert base.sensor_groups == {"block": ("x", "x_dot")} and base.observation_names == ("x", "x_dot")
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*(symmetric and normalized|Box observation space)")
        check_env(base)
    env.close()


def test_vector_tasks_keep_their_flat_box(env_id):
    env = lab.make(env_id).unwrapped
    if env.observation_cameras:  # a task that declares cameras observes a Dict (its layout: test_suite)
        assert isinstance(env.observation_space, gym.spaces.Dict)
        return
    assert isinstance(env.observation_space, gym.spaces.Box)
    assert sum(map(len, env.sensor_groups.values())) == env.observation_space.shape[0]


def test_frames_are_rendered_once_per_due_step_and_held_between(monkeypatch):
    from lab.sim import Renderer

    calls = []
    original = Renderer.render
    monkeypatch.setattr(Renderer, "render", lambda self, data, camera=-1: calls.append(camera) or original(self, data, camera))
    env = make_tiny()
    obs, _ = env.reset(seed=1)
    rights = [obs["right"]]
    for _ in range(6):
        obs, *_ = env.step(np.array([5.0]))
        rights.append(obs["right"])
    # left at 20 Hz: reset + 6 steps; right at 10 Hz: reset and steps 2, 4, 6.
    assert calls.count("left") == 7 and calls.count("right") == 4
    for k in (1, 3, 5):  # held: the odd steps show the frame of the step before
        assert rights[k].tobytes() == rights[k - 1].tobytes()
    assert rights[2].tobytes() != rights[1].tobytes()
    env.close()


def test_camera_rates_frame_sizes_and_names_are_checked():
    with pytest.raises(ValueError, match=r"Camera 'right': rate 10 Hz must divide the control rate 25 Hz"):
        TinyCameraEnv(control_rate_hz=25.0)

    TooFast = TinyCameraEnv.observing(Camera("left", 32, 24, rate_hz=40.0))
    with pytest.raises(ValueError, match="rate 40 Hz must divide the control rate 20 Hz"):
        TooFast()

    Huge = TinyCameraEnv.observing(Camera("left", 640, 480))
    with pytest.raises(ValueError, match=r"frame 640x480 exceeds the model's off-screen buffer 320x240"):
        Huge()

    Blind = TinyCameraEnv.observing(Camera("top", 32, 24))
    with pytest.raises(ValueError, match=r"'top'.*no such camera; cameras: \['left', 'right'\]"):
        Blind()

    with pytest.raises(TypeError, match="repeats the channel names"):
        TinyCameraEnv.observing(Camera("left", 8, 8), Camera("left", 8, 8))
    with pytest.raises(ValueError, match="without '/'"):
        Camera("a/b", 8, 8)


def test_frames_lag_by_the_observation_delay_in_whole_frames():
    actions = [np.array([5.0 * np.sin(0.3 * k)]) for k in range(12)]

    def run(**config):
        env = make_tiny(**config)
        obs, _ = env.reset(seed=2)
        rows = [obs]
        for action in actions:
            obs, *_ = env.step(action)
            rows.append(obs)
        env.close()
        return rows

    now, late = run(), run(observation_delay=0.1)  # 2 frames at 20 Hz, 1 frame at 10 Hz
    for n in range(len(now)):
        earlier = now[max(n - 2, 0)]  # right: one 10 Hz frame = two control steps
        assert late[n]["left"].tobytes() == earlier["left"].tobytes(), n
        assert late[n]["right"].tobytes() == earlier["right"].tobytes(), n
        np.testing.assert_allclose(late[n]["block"], earlier["block"], atol=1e-12)


def test_camera_task_rolls_out_and_round_trips_npz_and_minari_bit_for_bit(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    env = make_tiny(gains=(5.0, 1.5))
    policy = PushAndHold(env.unwrapped.config.gains)
    trajectories = [rollout(env, policy, steps=30, seed=seed, name=f"push-{seed}") for seed in (3, 4)]

    # env -> rollout: the recorded frames are the ones the env showed.
    obs, _ = env.reset(seed=3)
    shown = []
    for action in trajectories[0].actions:
        shown.append(obs)
        obs, *_ = env.step(action)
    traj = trajectories[0]
    assert traj.observations.tobytes() == np.stack([o["block"] for o in shown]).tobytes()
    for camera in ("left", "right"):
        assert traj.images[camera].tobytes() == np.stack([o[camera] for o in shown]).tobytes()
    assert traj.images["left"].shape == (30, 24, 32, 3) and traj.images["right"].shape == (30, 12, 16, 3)

    demos = demonstrations_from(env, trajectories, source="test:push")
    assert demos.cameras == {"left": 20.0, "right": 10.0} and demos.sensor_groups == {"block": ("x", "x_dot")}
    assert demos.env_id == SPEC.id and demos.env_spec["kwargs"] == {"gains": [5.0, 1.5]}

    # -> npz -> Minari -> back.
    loaded = load_npz(save_npz(demos, tmp_path / "tiny.npz"))
    assert equal(loaded, demos)
    dataset = to_minari(loaded, "lab-test/tiny-camera-v0")
    assert dataset.observation_space == env.observation_space
    assert dataset.action_space == gym.spaces.Box(-5.0, 5.0, (1,), np.float64)
    episode = dataset[0]
    assert episode.observations["left"].tobytes() == traj.images["left"].tobytes()  # raw, not JPEG
    back = from_minari("lab-test/tiny-camera-v0")
    assert equal(back, demos)
    for camera in ("left", "right"):
        assert back[1].images[camera].tobytes() == trajectories[1].images[camera].tobytes()

    # Minari's own client remakes the env, with the config it was recorded under.
    import minari

    remade = minari.load_dataset("lab-test/tiny-camera-v0").recover_environment()
    assert remade.unwrapped.config == env.unwrapped.config and remade.unwrapped.config.gains == (5.0, 1.5)
    first, _ = remade.reset(seed=3)
    assert first["left"].tobytes() == traj.images["left"][0].tobytes()
    remade.close()
    env.close()


def test_config_overrides_are_json_and_make_the_same_config():
    config = dict(actuator_noise_std=0.5, Q_diag=(2.0, 1.0, 12.0, 0.25), sensor_noise_std={"pole_angle": 0.01})
    env = lab.make("lab/CartPole-v0", **config).unwrapped
    overrides = env.config_overrides()
    assert overrides == {"actuator_noise_std": 0.5, "Q_diag": [2.0, 1.0, 12.0, 0.25],
                         "sensor_noise_std": {"pole_angle": 0.01}}
    again = lab.make("lab/CartPole-v0", **json.loads(json.dumps(overrides))).unwrapped
    assert again.config == env.config and isinstance(again.config.Q_diag, tuple)
    assert lab.make("lab/CartPole-v0").unwrapped.config_overrides() == {}


def test_a_cartpole_dataset_recovers_its_env_in_a_fresh_process(tmp_path):
    """What a new user does: record with the lab, open with Minari alone, remake the env."""
    import lab.domains as suite

    env = lab.make("lab/CartPole-v0", actuator_noise_std=0.5, episode_seconds=5.0)
    expert = suite.make_expert("lab/CartPole-v0", env)
    demos = demonstrations_from(env, [rollout(env, expert, steps=120, seed=0)], source="expert:lqr")
    assert demos.sensor_groups == {"state": ("x", "x_dot", "theta", "theta_dot")} and demos.cameras == {}
    dataset = to_minari(demos, "lab/cartpole/noisy-v0", data_path=tmp_path)
    assert dataset.action_space == gym.spaces.Box(-50.0, 50.0, (1,), np.float64)  # the actuator's ctrlrange

    code = (
        "import json, minari\n"
        "ds = minari.load_dataset('lab/cartpole/noisy-v0')\n"
        "env = ds.recover_environment()\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(json.dumps({'config': env.unwrapped.config_overrides(), 'low': env.action_space.low.tolist(),\n"
        "                  'steps': env.spec.max_episode_steps, 'obs': obs.tolist()}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "MINARI_DATASETS_PATH": str(tmp_path)}, cwd=tmp_path)
    remade = json.loads(out.stdout.splitlines()[-1])
    assert remade["config"] == {"actuator_noise_std": 0.5, "episode_seconds": 5.0}
    assert remade["low"] == [-50.0] and remade["steps"] == 300
    assert remade["obs"] == demos[0].observations[0].tolist()


def test_a_plain_gymnasium_env_rolls_out_and_exports(tmp_path):
    class Zero(Policy):
        def act(self, observation):
            return np.zeros(1, dtype=np.float32)

    env = gym.make("Pendulum-v1")
    traj = rollout(env, Zero(), steps=25, seed=0)
    assert traj.T == 25 and traj.states is None
    np.testing.assert_array_equal(traj.t, np.arange(25) * 0.05)  # Pendulum's dt
    assert traj.observations.shape == (25, 3) and not traj.actions.any()
    demos = demonstrations_from(env, [traj], source="zero")
    assert demos.observation_names == ("o0", "o1", "o2") and demos.action_names == ("a0",)
    assert demos.rate_hz == 20.0 and demos.env_id == "Pendulum-v1"
    dataset = to_minari(demos, "plain/pendulum-v0", data_path=tmp_path)
    assert dataset.action_space == env.action_space
    # Stored in the spaces' float32 (lossless: the env gave float32), so a Minari client finds
    # every observation and action in the dataset's spaces; the lab reads them back exactly.
    episode = dataset[0]
    assert episode.observations.dtype == np.float32 and episode.actions.dtype == np.float32
    assert all(dataset.observation_space.contains(o) for o in episode.observations)
    assert all(dataset.action_space.contains(a) for a in episode.actions)
    assert equal(from_minari(dataset), demos)
    assert dataset.recover_environment().spec.id == "Pendulum-v1"


class _Pixels(gym.Env):
    """A plain env with a Dict observation (a position and a picture) and no lab info keys."""

    observation_space = gym.spaces.Dict({"pixels": gym.spaces.Box(0, 255, (4, 5, 3), np.uint8),
                                         "pos": gym.spaces.Box(-1, 1, (2,), np.float32)})
    action_space = gym.spaces.Discrete(3)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        return self._obs(), {}

    def step(self, action):
        self.k += 1
        return self._obs(), 0.0, False, False, {}

    def _obs(self):
        return {"pixels": np.full((4, 5, 3), self.k, np.uint8), "pos": np.array([self.k / 10, -self.k / 10], np.float32)}


def test_a_plain_dict_env_records_its_pictures_and_needs_a_period():
    class Left(Policy):
        def act(self, observation):
            return 2

    with pytest.raises(ValueError, match="pass dt="):
        rollout(_Pixels(), Left(), steps=3)
    traj = rollout(_Pixels(), Left(), steps=3, dt=0.1)
    assert traj.observations.shape == (3, 2) and list(traj.images) == ["pixels"]
    assert traj.images["pixels"][:, 0, 0, 0].tolist() == [0, 1, 2] and traj.actions.tolist() == [[2.0]] * 3
    demos = demonstrations_from(_Pixels(), [traj], source="left", dt=0.1)
    assert demos.sensor_groups == {"pos": ("pos[0]", "pos[1]")} and demos.cameras == {"pixels": 10.0}
