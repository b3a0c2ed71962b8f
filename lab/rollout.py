"""Running a policy in an environment and recording what happened.

One loop serves demonstrations (an expert in an env), closed-loop evaluation of learned
policies, DAgger rollouts and videos. Row k of the returned trajectory pairs the observation
seen at time t_k with the action executed from it (after actuator noise and limits: what an
observer of the demonstrator would measure), and the true task state at t_k.

The trajectory records what the env's observation channels declare: the sensor readings as
the observation vector and, for a ``Dict`` observation, each camera's frames in ``images``.
Any Gymnasium env can be rolled out: without the lab's info keys (``time``, ``state``,
``executed_action``) time is the step index times the control period, the executed action is
the commanded one and no states are recorded.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from lab.data import Demonstrations, Trajectory
from lab.policy import Policy


@dataclass(frozen=True)
class _Layout:
    """Where a ``Dict`` observation's entries go: ``groups`` (key, width) are concatenated, in
    order, into the observation vector; ``cameras`` are image entries, recorded as frames."""

    groups: tuple[tuple[str, int], ...]
    cameras: tuple[str, ...]

    def split(self, observation: dict[str, Any]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        parts = [np.asarray(observation[key], dtype=np.float64).reshape(-1) for key, _ in self.groups]
        vector = np.concatenate(parts) if parts else np.zeros(0)
        return vector, {camera: observation[camera] for camera in self.cameras}


def _is_frame(space: gym.Space) -> bool:
    return isinstance(space, gym.spaces.Box) and space.dtype == np.uint8 and len(space.shape) == 3


def _layout(env: gym.Env) -> _Layout | None:
    """The layout of ``env``'s ``Dict`` observation (``None`` for any other space): a lab env's
    declared sensor groups and cameras, in declaration order; for another env its image
    entries (uint8 ``(H, W, C)`` Boxes) are cameras and the rest, in key order, the vector."""
    space = env.observation_space
    if not isinstance(space, gym.spaces.Dict):
        return None
    base = env.unwrapped
    declared_cameras = getattr(base, "observation_cameras", None)
    if declared_cameras is not None:
        cameras = tuple(c.name for c in declared_cameras)
    else:
        cameras = tuple(key for key, sub in space.spaces.items() if _is_frame(sub))
    keys = list(getattr(base, "sensor_groups", None) or [k for k in space.spaces if k not in cameras])
    groups = []
    for key in keys:
        shape = getattr(space.spaces[key], "shape", None)
        groups.append((key, int(np.prod(shape)) if shape else 1))  # Discrete and friends: one entry
    return _Layout(tuple(groups), cameras)


def _control_period(env: gym.Env, dt: float | None) -> float:
    """``dt`` if given, else the env's ``dt``, else ``1 / metadata["render_fps"]``."""
    for value in (dt, getattr(env.unwrapped, "dt", None)):
        if value is not None:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"the control period must be a positive number of seconds, got {value!r}")
            return float(value)
    fps = env.metadata.get("render_fps")
    if isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0:
        return 1.0 / fps
    raise ValueError(f"{type(env.unwrapped).__name__} reports no time in its info and has no dt or "
                     "metadata['render_fps']; pass dt= (the control period in seconds)")


def rollout(
    env: gym.Env,
    policy: Policy,
    *,
    steps: int,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    on_frame: Callable[[np.ndarray], None] | None = None,
    name: str = "",
    dt: float | None = None,
) -> Trajectory:
    """Run ``policy`` for up to ``steps`` control steps (stops early when the episode ends).

    The policy sees the env's observation as it is (a ``Dict`` with its frames for a camera
    task). ``on_frame`` receives ``env.render()`` after reset and after every step (for
    videos). ``dt`` is the control period when the env's info has no ``time`` (default the
    env's ``dt``, else ``1 / metadata["render_fps"]``). ``info`` of the trajectory records the
    seed, the return, and whether the episode terminated (failed) or was truncated.
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    layout = _layout(env)
    observation, info = env.reset(seed=seed, options=options)
    policy.reset()
    if on_frame is None and _NATIVE[0]:
        native = _native_rollout(env, policy, steps, seed=seed, name=name)
        if native is not None:
            return native
    has_time, has_state = "time" in info, "state" in info
    period = None if has_time else _control_period(env, dt)
    times, observations, actions, states = [], [], [], []
    frames: dict[str, list[np.ndarray]] = {camera: [] for camera in (layout.cameras if layout else ())}
    total_reward, terminated, truncated = 0.0, False, False
    if on_frame is not None:
        on_frame(env.render())
    for k in range(steps):
        times.append(info["time"] if has_time else k * period)
        if layout is None:
            observations.append(observation)
        else:
            vector, images = layout.split(observation)
            observations.append(vector)
            for camera, frame in images.items():
                frames[camera].append(frame)
        if has_state:
            states.append(info["state"])
        command = policy.act(observation)
        observation, reward, terminated, truncated, info = env.step(command)
        if "executed_action" in info:
            executed = info["executed_action"]
        else:  # a plain Gymnasium env does not say what was executed: the command is the best record
            executed = np.asarray(command, dtype=np.float64).reshape(-1)
        policy.observe(executed)
        actions.append(executed)
        total_reward += reward
        if on_frame is not None:
            on_frame(env.render())
        if terminated or truncated:
            break
    observations = np.asarray(observations)
    if observations.ndim != 2:  # a plain env's scalar or multi-dimensional Box: one row per step
        observations = observations.reshape(len(times), -1)
    return Trajectory(
        t=np.asarray(times),
        observations=observations,
        actions=np.asarray(actions),
        states=np.asarray(states) if has_state else None,
        images={camera: np.asarray(f) for camera, f in frames.items()} or None,
        info={
            "seed": None if seed is None else int(seed),
            "return": float(total_reward),
            "terminated": bool(terminated),
            "truncated": bool(truncated),
        },
        name=name,
    )


_NATIVE = [True]  # whether rollouts may take the native path (python_loop_only turns it off)


@contextlib.contextmanager
def python_loop_only():
    """Within the block, every rollout runs the Python loop, the native path off (the same
    numbers, bit for bit): for benchmarks that measure the native path's share of a speed-up."""
    before = _NATIVE[0]
    _NATIVE[0] = False
    try:
        yield
    finally:
        _NATIVE[0] = before


# Wrappers that neither change what a step does nor see it (a native rollout goes past them).
_TRANSPARENT_WRAPPERS = (gym.wrappers.TimeLimit, gym.wrappers.OrderEnforcing)


def _native_rollout(env: gym.Env, policy: Policy, steps: int, *, seed: int | None, name: str) -> Trajectory | None:
    """The episode in one compiled call, where the env offers a native plant
    (``MujocoEnv.native_plant``: ``lab.sim.native``) and the policy a native run
    (``Policy.run_native``), behind no wrapper but a time limit; ``None`` otherwise (nothing
    done: the Python loop runs). The same trajectory, bit for bit, as the Python loop."""
    limits, wrapper = [], env
    while isinstance(wrapper, gym.Wrapper):
        if not isinstance(wrapper, _TRANSPARENT_WRAPPERS):
            return None
        if isinstance(wrapper, gym.wrappers.TimeLimit):
            limits.append(wrapper)
        wrapper = wrapper.env
    base = env.unwrapped
    make_plant = getattr(base, "native_plant", None)
    if make_plant is None or getattr(type(policy), "run_native", Policy.run_native) is Policy.run_native:
        return None
    steps = min([steps] + [_steps_left(limit) for limit in limits])
    plant = make_plant(steps) if steps >= 1 else None
    if plant is None:
        return None
    status = policy.run_native(plant.function, plant.descriptor, plant.observation, steps)
    if status is None:
        return None
    # The env's counts as the Python loop leaves them: a step that raised was not counted. (After
    # an error the policy's exploration noise has been drawn for the whole episode; reset both.)
    counted = plant.completed_steps(status)
    for limit in limits:
        _count_steps(limit, counted)
    total_reward = base.end_native(plant, counted)
    plant.check(status)
    n = counted
    return Trajectory(
        t=plant.times[:n].copy(),
        observations=plant.observations[:n].copy(),
        actions=plant.actions[:n].copy(),
        states=plant.states[:n].copy(),
        images=None,
        info={
            "seed": None if seed is None else int(seed),
            "return": float(total_reward),
            "terminated": False,  # a native plant has no terminal states
            "truncated": any(_steps_left(limit) <= 0 for limit in limits),
        },
        name=name,
    )


# Gymnasium's TimeLimit (1.x) keeps its count in private attributes and offers no public one; the
# native rollout reads and advances it here only, as TimeLimit.step would for each step it took.
def _steps_left(limit: gym.wrappers.TimeLimit) -> int:
    return limit._max_episode_steps - limit._elapsed_steps


def _count_steps(limit: gym.wrappers.TimeLimit, steps: int) -> None:
    limit._elapsed_steps += steps


def _names(prefix: str, width: int) -> tuple[str, ...]:
    return tuple(f"{prefix}{j}" for j in range(width))


def env_spec_json(env: gym.Env) -> dict[str, Any]:
    """The JSON form of ``env``'s Gymnasium spec with the keyword arguments that make it again:
    a lab env's config overrides (``MujocoEnv.config_overrides``), another env's spec kwargs
    (without ``render_mode``, a viewing choice). Empty when the env has no spec (it was not
    made by ``gymnasium.make``), and with a warning when the spec cannot be written as JSON."""
    spec = env.spec
    if spec is None:
        return {}
    base = env.unwrapped
    try:
        if hasattr(base, "config_overrides"):
            kwargs = base.config_overrides()
        else:
            kwargs = {k: v for k, v in (spec.kwargs or {}).items() if k != "render_mode"}
        return json.loads(dataclasses.replace(spec, kwargs=kwargs).to_json())
    except (TypeError, ValueError) as exc:
        warnings.warn(f"the spec of env {spec.id!r} cannot be written as JSON ({exc}); demonstrations recorded in it "
                      "will not name a spec to make the env again from", stacklevel=2)
        return {}


def demonstrations_from(env: gym.Env, trajectories: list[Trajectory], *, source: str,
                        dt: float | None = None) -> Demonstrations:
    """Wrap trajectories recorded in ``env`` with its channel names, units, cameras, rate and
    env spec (``env_spec_json``). A lab env names its channels; for another env the vector
    entries are ``o0, o1, ...`` (a ``Dict`` entry ``key`` of width n: ``key[0] .. key[n-1]``)
    and the actions ``a0, a1, ...``; its rate is ``1 / dt`` (see ``rollout``)."""
    base = env.unwrapped
    layout = _layout(env)
    config = getattr(base, "config", None)
    rate_hz = float(config.control_rate_hz) if hasattr(config, "control_rate_hz") else 1.0 / _control_period(env, dt)
    width = trajectories[0].observations.shape[1] if trajectories else 0
    if hasattr(base, "observation_names"):
        observation_names = tuple(base.observation_names)
        groups = dict(getattr(base, "sensor_groups", None) or {})
    elif layout is not None:
        groups = {key: ((key,) if n == 1 else tuple(f"{key}[{j}]" for j in range(n))) for key, n in layout.groups}
        observation_names = tuple(label for labels in groups.values() for label in labels)
    else:
        observation_names, groups = _names("o", width), {}
    cameras: dict[str, float] = {}
    if layout is not None:
        declared = {c.name: c for c in getattr(base, "observation_cameras", ())}
        cameras = {camera: declared[camera].frame_rate(rate_hz) if camera in declared else rate_hz
                   for camera in layout.cameras}
    state_names: tuple[str, ...] = ()
    if trajectories and trajectories[0].states is not None:
        state_names = tuple(getattr(base, "state_names", None) or _names("s", trajectories[0].states.shape[1]))
    action_width = trajectories[0].actions.shape[1] if trajectories else 0
    env_spec = env_spec_json(env)
    return Demonstrations(
        trajectories=tuple(trajectories),
        observation_names=observation_names,
        action_names=tuple(getattr(base, "action_names", None) or _names("a", action_width)),
        state_names=state_names,
        units=dict(getattr(base, "units", None) or {}),
        rate_hz=rate_hz,
        env_id=env_spec.get("id", env.spec.id if env.spec is not None else ""),
        source=source,
        sensor_groups=groups,
        cameras=cameras,
        env_spec=env_spec,
    )
