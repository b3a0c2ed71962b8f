"""The native rollout (lab.sim.native's plant step called from the CTD agent's compiled loop)
against the Python loop it replaces: the same trajectories and learning, bit for bit, and the
Python loop wherever the native one cannot say the same."""

from __future__ import annotations

import numpy as np
import pytest

import lab
import lab.harness  # noqa: F401  (installs lab_experiments)
import lab.rollout
from lab.learners.ctd.dyna import learning_run
from lab.rollout import rollout
from lab.sim import SimulationError
from lab_experiments._swingup import swingup_agent, trial_measures


@pytest.fixture
def python_loop(monkeypatch):
    """Within the test: every rollout takes the Python loop."""

    def force() -> None:
        monkeypatch.setattr(lab.rollout, "_native_rollout", lambda *args, **kwargs: None)

    return force


def _learning(options: dict, *, native: bool, python_loop, steps: int = 240):
    env = lab.make("pendulum", max_episode_steps=steps)
    agent = swingup_agent(seed=4, **options)
    if not native:
        python_loop()
    curves = learning_run(env, agent, trials=3, steps=steps, mental_trials=1, mental_start=(np.pi, 0.05),
                          trial_measures=trial_measures(env), seed=4)
    return curves, agent


@pytest.mark.parametrize("options", [{}, {"prime_actor": True, "prime_model": True}, {"model": "true"}])
def test_native_learning_gives_the_python_loops_numbers_bit_for_bit(options, python_loop):
    native_curves, native = _learning(options, native=True, python_loop=python_loop)
    python_curves, python = _learning(options, native=False, python_loop=python_loop)
    for name in python_curves:
        np.testing.assert_array_equal(native_curves[name], python_curves[name], err_msg=name)
    assert native.trials_ == python.trials_
    for part in ("critic", "actor") if options.get("model") == "true" else ("critic", "model", "actor"):
        a, b = getattr(native, part).rfwr_, getattr(python, part).rfwr_
        assert a.n_updates_ == b.n_updates_ > 0, part
        np.testing.assert_array_equal(a.fields.rows[: a.n_fields], b.fields.rows[: b.n_fields], err_msg=part)
    assert native.rng_.standard_normal() == python.rng_.standard_normal()  # the noise drew as much


@pytest.mark.parametrize("config", [{}, {"observation_delay": 0.05}, {"control_rate_hz": 30.0}])
def test_a_native_rollout_records_what_the_python_loop_records_and_leaves_the_env_as_it_would(config, python_loop):
    runs = []
    for native in (True, False):
        if not native:
            python_loop()
        env = lab.make("pendulum", max_episode_steps=50, **config)
        agent = swingup_agent(seed=1, prime_actor=True)
        trajectory = rollout(env, agent, steps=80, seed=7)  # the time limit cuts it at 50
        runs.append((trajectory, env))
    (fast, fast_env), (slow, slow_env) = runs
    assert fast.t.shape == (50,) and fast.info == slow.info and fast.info["truncated"]
    for field in ("t", "observations", "actions", "states"):
        np.testing.assert_array_equal(getattr(fast, field), getattr(slow, field), err_msg=field)
    rate = config.get("control_rate_hz", 60.0)
    assert fast_env.unwrapped.physics.time == slow_env.unwrapped.physics.time == pytest.approx(50 / rate)
    np.testing.assert_array_equal(fast_env.unwrapped.last_action, slow_env.unwrapped.last_action)
    assert fast_env.unwrapped.control_steps == slow_env.unwrapped.control_steps == 50


def test_the_native_path_is_taken_only_where_it_says_the_same():
    def native(env, agent) -> bool:
        env.reset(seed=0)
        agent.reset()
        return lab.rollout._native_rollout(env, agent, 5, seed=0, name="") is not None

    assert native(lab.make("pendulum", max_episode_steps=10), swingup_agent(seed=0))
    python_step = swingup_agent(seed=0)
    python_step.use_compiled_step = False  # the agent has no native run
    assert not native(lab.make("pendulum", max_episode_steps=10), python_step)
    for noise in ({"sensor_noise_std": {"angle": 0.01}}, {"actuator_noise_std": 0.1},
                  {"disturbance_std": {"hinge": 0.1}}):  # the noise wrappers
        noisy = lab.make("pendulum", max_episode_steps=10, **noise)
        assert noisy.unwrapped.native_plant(5) is None and not native(noisy, swingup_agent(seed=0)), noise
    cartpole = lab.make("lab/CartPole-v0")  # terminal states need Python
    cartpole.reset(seed=0)
    assert cartpole.unwrapped.native_plant(5) is None
    from gymnasium.wrappers import TransformObservation

    wrapped = TransformObservation(lab.make("pendulum", max_episode_steps=10), lambda o: o, None)
    assert not native(wrapped, swingup_agent(seed=0))  # a wrapper might change what a step does
    # A task that does not say it supports native steps, or an agent with its own act or
    # observe: the native run would skip them.
    from lab.domains.pendulum.tasks import PendulumSwingUp, PendulumTask
    from lab.learners.ctd.agent import CTDAgent

    class OwnApply(PendulumTask):
        supports_native = False

        def apply(self, action, physics, advance, rng):
            advance(action)

    own_env = type("OwnApplyEnv", (PendulumSwingUp,), {"task_class": OwnApply})()
    own_env.reset(seed=0)
    assert own_env.native_plant(5) is None

    class OwnAct(CTDAgent):
        def act(self, observation):
            return super().act(observation)

    agent = swingup_agent(seed=0)
    agent.__class__ = OwnAct
    assert not native(lab.make("pendulum", max_episode_steps=10), agent)


def test_every_time_limit_is_kept(python_loop):
    """A time limit inside another: the tighter one ends the episode, both count the steps."""
    from gymnasium.wrappers import TimeLimit

    lengths = []
    for native in (True, False):
        if not native:
            python_loop()
        env = TimeLimit(lab.make("pendulum", max_episode_steps=50), max_episode_steps=30)
        trajectory = rollout(env, swingup_agent(seed=2), steps=80, seed=3)
        lengths.append((len(trajectory.t), trajectory.info["truncated"], env._elapsed_steps, env.env._elapsed_steps))
    assert lengths[0] == lengths[1] == (30, True, 30, 30)


def test_a_diverging_native_rollout_raises_the_simulations_error(python_loop):
    """A state MuJoCo cannot integrate (θ̇ = 1e300 overflows) fails as the Python loop fails."""
    errors = []
    for native in (True, False):
        if not native:
            python_loop()
        env = lab.make("pendulum", max_episode_steps=20)
        with pytest.raises(SimulationError) as caught:
            rollout(env, swingup_agent(seed=0), steps=20, seed=0, options={"state": [0.0, 1e300]})
        errors.append(str(caught.value))
    assert errors[0] == errors[1]


def test_wrapped_coordinates_must_be_the_tasks_own():
    from lab.domains.pendulum.tasks import PendulumTask

    with pytest.raises(TypeError, match="wrapped_states names \\['phi'\\]"):
        type("Strange", (PendulumTask,), {"observation_channels": PendulumTask.observation_channels,
                                         "wrapped_states": ("phi",)})


def test_a_task_that_supports_native_steps_keeps_the_hooks_the_native_plant_replaces():
    """The native plant steps the actuators, reads the sensors and wraps the declared angles
    itself, and has no terminal states: a task saying ``supports_native`` must keep the
    base's ``state``, ``apply``, ``observe`` and ``failed`` and observe no camera."""
    import gymnasium as gym

    from lab.envs import Task
    from lab.envs.registry import env_class, registered

    native = []
    for env_id in registered():
        task = env_class(gym.spec(env_id).entry_point).task_class
        if task.supports_native:
            native.append(env_id)
            assert not task.observation_cameras, env_id
            for hook in ("state", "apply", "observe", "failed"):
                assert getattr(task, hook) is getattr(Task, hook), (env_id, hook)
    assert native == ["lab/Pendulum-v0"]
