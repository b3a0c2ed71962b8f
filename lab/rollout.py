"""Running a policy in an environment and recording what happened.

One loop serves demonstrations (an expert in an env), closed-loop evaluation of learned
policies, DAgger rollouts and videos. Row k of the returned trajectory pairs the observation
seen at time t_k with the action executed from it (after actuator noise and limits: what an
observer of the demonstrator would measure), and the true task state at t_k.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from lab.data import Demonstrations, Trajectory
from lab.policy import Policy


def rollout(
    env: gym.Env,
    policy: Policy,
    *,
    steps: int,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    on_frame: Callable[[np.ndarray], None] | None = None,
    name: str = "",
) -> Trajectory:
    """Run ``policy`` for up to ``steps`` control steps (stops early when the episode ends).

    ``on_frame`` receives ``env.render()`` after reset and after every step (for videos).
    ``info`` of the trajectory records the seed, the return, and whether the episode
    terminated (failed) or was truncated.
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    observation, info = env.reset(seed=seed, options=options)
    policy.reset()
    times, observations, actions, states = [], [], [], []
    total_reward, terminated, truncated = 0.0, False, False
    if on_frame is not None:
        on_frame(env.render())
    for _ in range(steps):
        times.append(info["time"])
        observations.append(observation)
        states.append(info["state"])
        command = policy.act(observation)
        observation, reward, terminated, truncated, info = env.step(command)
        executed = info["executed_action"]
        policy.observe(executed)
        actions.append(executed)
        total_reward += reward
        if on_frame is not None:
            on_frame(env.render())
        if terminated or truncated:
            break
    return Trajectory(
        t=np.asarray(times),
        observations=np.asarray(observations),
        actions=np.asarray(actions),
        states=np.asarray(states),
        info={
            "seed": None if seed is None else int(seed),
            "return": float(total_reward),
            "terminated": bool(terminated),
            "truncated": bool(truncated),
        },
        name=name,
    )


def demonstrations_from(env: gym.Env, trajectories: list[Trajectory], *, source: str) -> Demonstrations:
    """Wrap trajectories recorded in ``env`` with its channel names, units and rate."""
    base = env.unwrapped
    return Demonstrations(
        trajectories=tuple(trajectories),
        observation_names=tuple(base.observation_names),
        action_names=tuple(base.action_names),
        state_names=tuple(base.state_names),
        units=dict(base.units),
        rate_hz=float(base.config.control_rate_hz),
        env_id=env.spec.id if env.spec is not None else "",
        source=source,
    )
