"""The arm-held pole's demonstrations as a robot records them, and the closed-loop score with the
person labelling: what arm-pole-dual and arm-pole-gain-margin share beyond ``_arm_pole``.

``record_demonstration`` records the run's person through ``lab.rollout``; ``vision_view``
turns a recording into the learners' data on one of two action channels (the fingertip's
acceleration observed from vision, 001's "u = x_dd observed", or the commands the servo
received). A change here stales both experiments' records (not arm-pole's).
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from lab.data import Trajectory
from lab.domains.arm_pole import person
from lab.harness import Scale
from lab.learners.policy_id.evaluation import closed_loop_score
from lab.rollout import rollout
from lab_experiments._arm_pole import make_env, measured, seed_for

CHANNELS = ("observed", "commanded")
ACCELERATION_WINDOW = 15  # frames, as PredictiveLQR's derivatives (arm-pole)
MAX_DEMO_ATTEMPTS = 5  # a person who drops the pole demonstrates again, up to this often


def vision_view(recording: Trajectory, pole_length: float, dt: float, delay: int, channel: str = "observed") -> Trajectory:
    """The learners' data from a recording of the robot (``rollout``: its observations are the
    delayed blob measurements, its actions the commands the servo received): observations
    unchanged, actions the fingertip acceleration observed from the observations alone
    (module docstring) or, for ``channel="commanded"``, the recorded commands. Both channels
    keep the same rows. The recording's states are never read."""
    if channel not in CHANNELS:
        raise ValueError(f"channel must be one of {list(CHANNELS)}, got {channel!r}")
    observations = np.asarray(recording.observations, dtype=np.float64)
    half = ACCELERATION_WINDOW // 2
    T = observations.shape[0] - delay - 1  # rows whose command's effect has been seen
    if T - 2 * half < 1:
        raise ValueError(f"recording has {observations.shape[0]} rows; the vision channel needs more than "
                         f"{delay + 1 + 2 * half}")
    fingertip = np.array([measured(o, pole_length)[[0, 2]] for o in observations])
    seen = scipy.signal.savgol_filter(fingertip, ACCELERATION_WINDOW, 2, deriv=2, delta=dt, axis=0, mode="interp")
    # Command k is held over [t_k, t_k+1); the accelerations at those instants are seen delay frames later.
    observed = 0.5 * (seen[delay:delay + T] + seen[delay + 1:delay + 1 + T])
    rows = np.arange(half, T - half)  # centred estimates only
    actions = observed[rows] if channel == "observed" else np.asarray(recording.actions, dtype=np.float64)[rows]
    return Trajectory(t=np.asarray(recording.t)[rows], observations=observations[rows], actions=actions,
                      name=recording.name)


def person_parameters(env, setup: dict):
    """The run's person: the parameters every draw of their motor noise shares."""
    return person(env, seed=setup["person_seed"]).parameters


def record_demonstration(setup: dict, seconds: float, seed: int, parameters=None, **robot) -> tuple[Trajectory, int]:
    """The run's person (``parameters``, by default ``person_parameters``) balancing for
    ``seconds``, recorded by ``rollout`` (again, with another draw of their motor noise and start,
    if they drop the pole); the recording and the attempts. ``robot``: settings of the arm
    (``IDEAL_SERVO``)."""
    env = make_env(setup, seconds, **robot)
    parameters = person_parameters(env, setup) if parameters is None else parameters
    for attempt in range(MAX_DEMO_ATTEMPTS):
        demonstrator = person(env, seed=seed_for(seed, 50, attempt), parameters=parameters)
        recording = rollout(env, demonstrator, steps=env.unwrapped.config.max_episode_steps, seed=seed_for(seed, 60, attempt))
        if not recording.info["terminated"]:
            env.close()
            return recording, attempt + 1
    raise RuntimeError(f"run {seed}: the person dropped the pole in {MAX_DEMO_ATTEMPTS} demonstrations of {seconds} s")


def person_labeller(env, parameters, seed: int):
    """The run's person (another draw of their motor noise) as DAgger's and the score's labeller."""
    return person(env, seed=seed_for(seed, 70), parameters=parameters)


def evaluation_seeds(seed: int, trials: int) -> list[int]:
    """The seeds of run ``seed``'s evaluation trials, the same for every condition."""
    return [seed_for(seed, 1000 + e) for e in range(trials)]


def closed_loop(env, policy, labeller, seed: int, scale: Scale) -> tuple[float, float]:
    """Mean seconds balanced over the evaluation trials, and the command RMSE against the labels."""
    score = closed_loop_score(env, policy, labeller, steps=env.unwrapped.config.max_episode_steps,
                              seeds=evaluation_seeds(seed, int(scale.eval_trials)), with_expert_returns=False)
    return float(np.mean(score.steps) * env.unwrapped.dt), score.rmse
