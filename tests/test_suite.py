"""Suite-wide checks (dm_control style), iterating the registry: every domain has its model
folder and page, every model compiles and steps under random controls without warnings, every
task's env passes Gymnasium's checker, is deterministic under reset(seed), differs across
seeds, reads its state through named accessors, renders, and refuses bad input; every expert
builds and acts. A new domain is checked here without editing this file."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lab
import lab.domains as suite
from lab.envs import Sensors
from lab.sim import Simulation, list_models, load_model, model_folder, model_path
from tests.conftest import noisy_config, random_actions

DOMAINS = [d.name for d in suite.domains()]
EXPERTS = [(d.name, x.name) for d in suite.domains() for x in d.experts]


@pytest.mark.parametrize("name", DOMAINS)
def test_domain_has_model_folder_with_bare_model_scene_and_page(name):
    domain = suite.domain(name)
    folder = model_folder(domain.model)
    assert (folder / f"{domain.model}.xml").is_file()
    assert model_path(domain.model).name == "scene.xml"
    page = (folder / "README.md").read_text()
    assert "| quantity | value | unit | source |" in page, f"{folder}/README.md has no table of units and sources"
    assert domain.model in list_models()


@pytest.mark.parametrize("name", DOMAINS)
def test_every_task_of_a_domain_resolves_by_env_id_domain_and_task_name(name):
    domain = suite.domain(name)
    for task in domain.tasks:
        assert task.domain == name
        assert suite.task(task.env_id) == task == suite.task(f"{name}/{task.name}")
        assert task.env_id in lab.list_envs()
        assert lab.make(task.env_id).unwrapped.model_name == domain.model
    assert suite.task(name) == domain.tasks[0]


def test_an_unknown_name_lists_what_is_known():
    with pytest.raises(KeyError, match="lab/CartPole-v0"):
        suite.task("cartpol")


@pytest.mark.parametrize("model", list_models())
def test_model_steps_five_seconds_under_random_controls_without_warnings(model):
    mj = load_model(model)
    sim = Simulation(mj, mj.opt.timestep * 10)
    sim.reset()  # the home keyframe
    rng = np.random.default_rng(0)
    steps = int(round(5.0 / sim.control_dt))
    for _ in range(steps):
        # Simulation.step raises SimulationError on any MuJoCo warning or non-finite state.
        sim.step(rng.uniform(sim.ctrl_low, sim.ctrl_high))
    assert sim.time == pytest.approx(5.0)
    assert all(w.number == 0 for w in sim.data.warning)
    assert np.all(np.isfinite(sim.qpos())) and np.all(np.isfinite(sim.qvel()))


@pytest.mark.parametrize("model", list_models())
def test_model_has_named_elements_and_home_keyframe(model):
    mj = load_model(model)
    assert mj.key("home").id == 0
    for kind, count in (("joint", mj.njnt), ("actuator", mj.nu), ("sensor", mj.nsensor), ("camera", mj.ncam)):
        for i in range(count):
            assert getattr(mj, kind)(i).name, f"{model}: unnamed {kind} {i}"
    for i in range(1, mj.nbody):
        assert mj.body(i).name, f"{model}: unnamed body {i}"
    assert mj.ncam >= 1, f"{model}: no named camera"


@pytest.mark.parametrize(("name", "expert"), EXPERTS)
def test_every_expert_builds_and_acts_within_the_action_space(name, expert):
    env = lab.make(name)
    policy = suite.domain(name).expert(expert).build(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    action = np.asarray(policy.act(obs))
    assert action.shape == env.action_space.shape and np.all(np.isfinite(action))
    assert env.action_space.contains(action.astype(env.action_space.dtype))


def test_named_accessors_read_the_true_state(env_id):
    env = lab.make(env_id).unwrapped
    physics = env.physics
    assert len(physics.state_accessors) == len(env.state_names), "declare one accessor per state coordinate"
    n = len(env.state_names)
    state = np.linspace(0.1, 0.2, n)
    _, info = env.reset(seed=0, options={"state": state})
    np.testing.assert_allclose([getattr(physics, a)() for a in physics.state_accessors], state)
    env.step(env.action_space.sample())
    np.testing.assert_allclose([getattr(physics, a)() for a in physics.state_accessors], env.state())


def test_declared_channels_name_every_observation_entry_with_a_unit(env_id):
    env = lab.make(env_id).unwrapped
    space = env.observation_space
    if env.observation_cameras:  # a Dict: one Box per sensor group, one image per camera
        groups = [c for c in env.observation_channels if isinstance(c, Sensors)]
        assert list(space) == sorted([*(g.name for g in groups), *(c.name for c in env.observation_cameras)])
        assert sum(space[g.name].shape[0] for g in groups) == len(env.observation_names)
        assert all(space[c.name].shape == c.shape for c in env.observation_cameras)
    else:
        assert space.shape == (len(env.observation_names),)
    assert all(env.units[label] for label in (*env.observation_names, *env.action_names))


def _flat(observation) -> np.ndarray:
    """An observation as one float vector (a ``Dict``'s entries, sensors and frames, in key order)."""
    if isinstance(observation, dict):
        return np.concatenate([np.asarray(observation[key], dtype=np.float64).ravel() for key in sorted(observation)])
    return observation


def _trajectory(env_id: str, seed: int, steps: int = 500) -> np.ndarray:
    env = lab.make(env_id, **noisy_config(env_id), max_episode_steps=10_000)
    if env.unwrapped.observation_cameras:  # a rendered frame per step costs ~20 ms: fewer steps
        steps = min(steps, 100)
    obs, _ = env.reset(seed=seed)
    rows = [_flat(obs)]
    for action in random_actions(env, steps, seed=123):
        obs, reward, terminated, truncated, info = env.step(action * 0.2)
        rows.append(np.concatenate([_flat(obs), [reward], info["state"], info["executed_action"]]))
        if terminated:
            obs, _ = env.reset()
            rows.append(_flat(obs))
    return np.concatenate(rows)


def test_every_env_is_registered_with_lab_and_gymnasium(env_id):
    assert env_id in gym.registry
    assert gym.make(env_id).unwrapped.__class__ is lab.make(env_id).unwrapped.__class__


def test_import_lab_registers_exactly_the_suites_env_ids():
    """`import lab` registers the ids from lab/domains/env_ids.json without importing a domain;
    the table must be what the suite registers (a new domain adds its ids there)."""
    import json

    table = json.loads(open(lab.ENV_IDS_FILE).read())
    expected = {t.env_id: {"entry_point": t.entry_point, "max_episode_steps": gym.spec(t.env_id).max_episode_steps}
                for t in suite.tasks()}
    assert table == expected, f"{lab.ENV_IDS_FILE} must read:\n{json.dumps(expected, indent=2)}"


def test_gymnasium_makes_every_id_after_import_lab_alone():
    """What a Gymnasium user writes, in a fresh interpreter: `import lab` and nothing else of
    the lab; the domains are not imported until an env is made."""
    import subprocess
    import sys

    script = ("import sys, gymnasium, lab\n"
              "gymnasium.register_envs(lab)\n"
              "assert 'lab.domains' not in sys.modules, 'import lab imported the domains'\n"
              "for env_id in lab.list_envs():\n"
              "    env = gymnasium.make(env_id)\n"
              "    env.reset(seed=0)\n"
              "    print(env_id, env.spec.max_episode_steps, type(env.unwrapped).__name__)\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert [line.split()[0] for line in out.splitlines()] == lab.list_envs()
    for line in out.splitlines():
        env_id, steps, name = line.split()
        assert int(steps) == lab.make(env_id).spec.max_episode_steps
        assert name == type(lab.make(env_id).unwrapped).__name__


def test_gymnasium_vector_envs_and_standard_wrappers_work_on_every_id(env_id):
    """What a Gymnasium user does first: a vector env of two, and the usual wrappers (episode
    statistics, clipped and rescaled actions, a flat observation for the Dict-observation tasks)."""
    from gymnasium.wrappers import ClipAction, FlattenObservation, RecordEpisodeStatistics, RescaleAction

    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync")
    observations, _ = envs.reset(seed=[0, 1])
    assert envs.single_observation_space.contains(_entry(observations, envs.single_observation_space, 0))
    actions = np.stack([envs.single_action_space.sample() for _ in range(2)])
    observations, rewards, terminated, truncated, _ = envs.step(actions)
    assert rewards.shape == (2,) and terminated.shape == truncated.shape == (2,)
    envs.close()

    env = RecordEpisodeStatistics(ClipAction(RescaleAction(gym.make(env_id), -1.0, 1.0)))  # ClipAction unbounds
    if isinstance(env.observation_space, gym.spaces.Dict):
        env = FlattenObservation(env)
    observation, _ = env.reset(seed=0)
    assert env.observation_space.contains(observation)
    for _ in range(3):
        observation, *_ = env.step(np.full(env.action_space.shape, 2.0))  # clipped to 1: the top of the range
        assert env.observation_space.contains(observation)
    assert gym.make(env_id).spec.max_episode_steps == lab.make(env_id).spec.max_episode_steps
    env.close()


def _entry(batch, space, i):
    """Entry ``i`` of a batched observation (a Dict of arrays, or an array)."""
    if isinstance(space, gym.spaces.Dict):
        return {k: batch[k][i] for k in space.spaces}
    return batch[i]


# The lab's spaces are in physical units (N, N m; unbounded readings under noise) on purpose,
# so Gymnasium's advice to normalise them is expected; everything else must pass.
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")
def test_check_env_passes(env_id):
    for config in ({}, noisy_config(env_id)):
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
    if isinstance(obs, dict):  # every sensor reading varies; a camera's frame changes somewhere
        cameras = {c.name for c in env.unwrapped.observation_cameras}
        for key in obs:
            spread = np.std([row[key] for row in rows], axis=0)
            assert (spread.max() > 0) if key in cameras else np.all(spread > 0), f"channel {key!r} never changes"
    else:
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
