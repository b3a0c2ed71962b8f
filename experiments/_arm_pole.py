"""What the arm-held-pole experiments share (arm-pole, arm-pole-dual, arm-pole-gain-margin): a
run's pole, robot and person, the env, the learners' view of a measurement, one trial, and
001's recipe learner. ``_arm_pole_demonstrations`` adds the person's recorded demonstrations
and the closed-loop score that arm-pole-dual and arm-pole-gain-margin use.

Experiments import these helpers, never each other. A helper's whole text (and what it imports)
is in the fingerprint of every job that imports it, so a change here stales all three
experiments' records; keep it to what they all need.
"""

from __future__ import annotations

import numpy as np

import lab
from lab.data import Trajectory
from lab.domains.arm_pole import constants
from lab.domains.arm_pole.vision import pole_coordinates
from lab.learners.lqr.predictive import PredictiveLQR

DEMO_SECONDS = 30.0  # 001: "a 30 second long demonstration"
BALANCED_SECONDS = 60.0  # 001: trials "aborted after successful balancing of 60 seconds"
Q_AXIS = (10.0, 0.0, 50.0, 0.0)  # the learner's cost on (x, x_dot, theta, theta_dot), ours
R_COMMAND = 0.01  # on the commanded acceleration, ours
EXPLORATION = 1.0  # m/s^2 while no model is usable, ours


def seed_for(*parts: int) -> int:
    """The seed of one random stream of a run, named by ``parts`` (the run's seed first)."""
    return int(np.random.SeedSequence(list(parts)).generate_state(1)[0])


def run_setup(seed: int) -> dict:
    """Run ``seed``'s pole, robot and person."""
    names = list(constants.POLES)
    pole = names[seed % len(names)]
    length, mass = constants.POLES[pole]
    return {"pole": pole, "pole_length": length, "pole_mass": mass, "robot_seed": seed, "person_seed": seed_for(seed, 7)}


def make_env(setup: dict, seconds: float, **config):
    return lab.make("lab/ArmPole-v0", pole_length=setup["pole_length"], pole_mass=setup["pole_mass"],
                    robot_seed=setup["robot_seed"], episode_seconds=seconds, **config)


def measured(observation: np.ndarray, pole_length: float) -> np.ndarray:
    """The learners' view of a measurement: (x, theta_x, y, theta_y), per axis."""
    x, y, theta_x, theta_y = pole_coordinates(observation, pole_length)
    return np.array([x, theta_x, y, theta_y])


def trial(env, policy, seed: int, pole_length: float, on_step=None) -> tuple[float, bool]:
    """One trial of ``policy`` (acting on ``measured``); seconds balanced and whether it dropped."""
    observation, info = env.reset(seed=seed)
    policy.reset()
    steps, dropped = 0, False
    for _ in range(env.unwrapped.config.max_episode_steps):
        action = policy.act(measured(observation, pole_length))
        observation, _, terminated, truncated, info = env.step(action)
        policy.observe(info["executed_action"])
        steps += 1
        if on_step is not None:
            on_step(env, info)
        if terminated:
            dropped = True
            break
        if truncated:
            break
    return steps * env.unwrapped.dt, dropped


def recipe_learner(env, seed: int, command_source: str = "observed", delay_handling: str = "predict",
                   model_inputs: str = "pole") -> PredictiveLQR:
    """001's recipe (``arm-pole``'s ``demo`` condition by default) for ``env``'s arm: the pole's
    model by RFWR, the Riccati policy on it, a Kalman predictor across the delay."""
    base = env.unwrapped
    return PredictiveLQR(n_axes=2, dt=base.dt, delay=base.task.delay_frames, Q=np.diag(Q_AXIS), R=R_COMMAND,
                         command_source=command_source, model_inputs=model_inputs,
                         delay_handling=delay_handling,
                         exploration_std=EXPLORATION, action_limit=float(base.action_space.high[0]),
                         seed=seed_for(seed, 3))


def measured_view(recording, pole_length: float, name: str = "") -> Trajectory:
    """A recording of the person (a ``lab.data.Trajectory`` of blob measurements and commands)
    as the learners see it: each observation ``measured``, the commands as recorded."""
    view = np.array([measured(o, pole_length) for o in recording.observations])
    return Trajectory(t=recording.t, observations=view, actions=recording.actions, name=name)


def recipe_from_demonstration(env, seed: int, recording, pole_length: float) -> PredictiveLQR:
    """001's recipe learned from a recording of the person (``_arm_pole_demonstrations.record_demonstration``'s)."""
    return recipe_learner(env, seed).fit(measured_view(recording, pole_length))
