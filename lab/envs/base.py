"""The shared machinery of the lab's MuJoCo environments.

A domain's task (``lab/domains/<name>/tasks.py``) is a ``lab.envs.Task``: it names its MJCF
model, declares its observation channels (``lab.envs.channels``) and the state, and implements
the task contract (initial state, reward, failure, and the hooks ``lab.envs.task`` lists);
its physics with named accessors is a ``lab.envs.Physics``. ``MujocoEnv`` runs a task: the
domain's env class only names it (``task_class``). Configuration is a frozen dataclass next to
the task (rates, noise, delays, episode length), never literals in step code. Noise and delay
are not flags inside the env: they are ``lab.sim`` wrappers and MuJoCo sensor delays composed
from the config. A task with sensor groups only observes a flat ``Box``; a task with cameras a
``Dict`` with one entry per channel (see ``lab.envs.channels``).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np

from lab.checks import check_number
from lab.envs.channels import Camera, Sensors
from lab.envs.task import Task
from lab.sim import ActuatorNoise, ForceDisturbance, Renderer, SensorNoise, Simulation, load_model
from lab.sim.errors import ModelError, SimulationError

if TYPE_CHECKING:
    from lab.sim.native import NativePlant


@dataclass(frozen=True)
class EnvConfig:
    """Settings every environment has. Domains subclass it with their task's settings.

    Attributes:
        control_rate_hz: rate of ``step`` calls; a whole divisor of the physics rate.
        episode_seconds: episode length for the registered time limit.
        sensor_noise_std: Gaussian noise per observation sensor name, in the sensor's units.
        actuator_noise_std: Gaussian noise added to each command before execution (it shows in
            ``info["executed_action"]``: a measured, imprecise execution).
        disturbance_std: unmeasured Gaussian generalised forces per joint name (process noise
            that no observation or recorded action reveals).
        observation_delay: seconds by which every observation sensor lags the state
            (MuJoCo's own sensor history, exact to the physics step). Camera channels lag by
            ``round(observation_delay * rate)`` whole frames of their own rate (a frame delay
            line, filled with the first frame at reset as the sensor history is).
        render_camera, render_width, render_height: what ``render()`` shows.
    """

    control_rate_hz: float = 60.0
    episode_seconds: float = 60.0
    sensor_noise_std: Mapping[str, float] = field(default_factory=dict)
    actuator_noise_std: float | tuple[float, ...] = 0.0
    disturbance_std: Mapping[str, float] = field(default_factory=dict)
    observation_delay: float = 0.0
    render_camera: str = ""
    render_width: int = 320
    render_height: int = 240

    # What each field may hold, checked when a config is made (``dataclasses.replace`` too):
    # "positive", "non-negative" or "finite" numbers (each entry of a tuple), "angle-spread"
    # (0 to pi: the half-width of a uniform start angle; beyond pi it wraps the circle more
    # than once, and Hypothesis found a spread of 1e10 that MuJoCo called diverged at the
    # first step), and, for the noise mappings, names to non-negative standard deviations. A
    # field annotated ``float`` must be a finite number even when not listed. Subclasses add
    # their own fields' limits.
    LIMITS: ClassVar[Mapping[str, str]] = {
        "control_rate_hz": "positive", "episode_seconds": "positive", "actuator_noise_std": "non-negative",
        "observation_delay": "non-negative", "render_width": "positive", "render_height": "positive",
        "sensor_noise_std": "mapping", "disturbance_std": "mapping",
    }

    def __post_init__(self) -> None:
        limits: dict[str, str] = {}
        for klass in reversed(type(self).__mro__):
            limits.update(klass.__dict__.get("LIMITS", {}))
        for f in dataclasses.fields(self):
            value, where = getattr(self, f.name), f"{type(self).__name__}.{f.name}"
            kind = limits.get(f.name)
            if kind == "mapping":
                if not isinstance(value, Mapping):
                    raise ValueError(f"{where} maps names to standard deviations, e.g. {{\"name\": 0.01}}; got {value!r}")
                for key, std in value.items():
                    _check_number(f"{where}[{key!r}]", std, "non-negative")
            elif f.type in ("int", int):
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise ValueError(f"{where} must be a whole number, got {value!r}")
                _check_number(where, value, kind or "finite")
            elif kind is not None or f.type in ("float", float):
                sequence = isinstance(value, (tuple, list, np.ndarray))
                if sequence and ("tuple" not in str(f.type) or np.size(value) == 0):
                    raise ValueError(f"{where} must be a number{' or a non-empty tuple' if 'tuple' in str(f.type) else ''}"
                                     f", got {value!r}")
                for entry in (np.ravel(value).tolist() if sequence else (value,)):
                    _check_number(where, entry, kind or "finite")
        if self.observation_delay > self.episode_seconds:  # MuJoCo would keep a history of it all (~GB)
            raise ValueError(f"{type(self).__name__}.observation_delay must be at most episode_seconds "
                             f"({self.episode_seconds:g} s): a longer delay shows nothing of the episode; got "
                             f"{self.observation_delay!r}")
        steps = self.episode_seconds * self.control_rate_hz
        if not (math.isfinite(steps) and round(steps) >= 1):
            raise ValueError(f"{type(self).__name__}: episode_seconds × control_rate_hz = {steps:g} control steps; "
                             "an episode needs at least one")

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.episode_seconds * self.control_rate_hz))


class MujocoEnv(gym.Env):
    """A Gymnasium environment running one domain's task (``task_class``, a ``lab.envs.Task``)
    over its MJCF model.

    The env owns the simulation (the config's noise wrappers over the noise-free physics), the
    spaces, the camera channels' frame delay lines and the Gymnasium API; the task (``task``)
    and the domain's physics with its named accessors (``physics``) are public objects it
    holds. A domain's env class only names its task: ``class CartPoleBalance(MujocoEnv):
    task_class = CartPoleTask``. The task's declarations (``model_name``, ``config_class``,
    ``observation_channels``, ``state_names`` ...) are readable on the env class too.

    Observation: without cameras the task's observation vector (a float64 ``Box``); with
    cameras a ``Dict`` (keys sorted, as Gymnasium and Minari order them) of each sensor
    group's slice of that vector and each camera's frame. Camera frames are rendered from the
    noise-free physics (sensor noise does not touch them), once on every control step a frame
    is due, and held in between.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 60}
    task_class: ClassVar[type[Task]]
    # The task's declarations, copied onto the env class (see __init_subclass__).
    _DECLARATIONS: ClassVar[tuple[str, ...]] = (
        "model_name", "config_class", "observation_channels", "action_names", "action_units", "state_names",
        "state_index", "wrapped_states", "wrapped_observations", "observation_sensors", "observation_names",
        "sensor_groups", "observation_cameras", "units")
    model_name: ClassVar[str]
    config_class: ClassVar[type[EnvConfig]] = EnvConfig
    observation_cameras: ClassVar[tuple[Camera, ...]] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        task = cls.__dict__.get("task_class")
        if task is None:
            return
        if not (isinstance(task, type) and issubclass(task, Task) and hasattr(task, "observation_sensors")):
            raise TypeError(f"{cls.__name__}.task_class must be a lab.envs.Task with observation_channels, got {task!r}")
        for name in cls._DECLARATIONS:
            setattr(cls, name, getattr(task, name))

    @classmethod
    def observing(cls, *channels: Sensors | Camera, name: str | None = None) -> type[MujocoEnv]:
        """This env class with ``channels`` as its observation (its task subclassed to declare
        them): for benchmarks and tests that watch a camera the task does not observe."""
        task = type(f"{cls.task_class.__name__}Observing", (cls.task_class,), {"observation_channels": channels})
        return type(name or f"{cls.__name__}Observing", (cls,), {"task_class": task})

    def __init__(self, render_mode: str | None = None, config: EnvConfig | None = None, **overrides: Any):
        config = config if config is not None else self.config_class()
        if not isinstance(config, self.config_class):
            raise TypeError(f"{type(self).__name__} needs a {self.config_class.__name__}, got {type(config).__name__}")
        known = {f.name for f in dataclasses.fields(config)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(f"{type(self).__name__}: unknown config fields {unknown}; known: {sorted(known)}")
        self.config = dataclasses.replace(config, **_from_json_form(config, overrides))
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.config.control_rate_hz}

        model, sim = self._simulation_of(self.config)
        self.sim = sim
        self._simulation = sim.unwrapped  # noise-free physics, for the true state
        self.physics = self.task_class.physics_class(self._simulation)

        groups = [c for c in self.observation_channels if isinstance(c, Sensors)]
        group_sizes = {g.name: sum(int(model.sensor(s).dim[0]) for s in g.sensors) for g in groups}
        for g in groups:
            if len(g.labels) != group_sizes[g.name]:
                raise ValueError(f"{type(self).__name__}: Sensors {g.name!r} has {len(g.labels)} labels for "
                                 f"{group_sizes[g.name]} readings of {list(g.sensors)} in model {self.model_name!r}; "
                                 "give one label and unit per reading")
        obs_dim = sum(group_sizes.values())
        self._frame_intervals = self._camera_frame_intervals(model)
        self.task = self.task_class(self.config, self.physics)
        space = self.task.action_space(self.physics)
        self.action_space = space if space is not None else gym.spaces.Box(sim.ctrl_low, sim.ctrl_high, dtype=np.float64)
        if not self.observation_cameras:
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float64)
        else:
            self.observation_space = gym.spaces.Dict({
                **{name: gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
                   for name, size in group_sizes.items()},
                **{c.name: gym.spaces.Box(0, 255, shape=c.shape, dtype=np.uint8) for c in self.observation_cameras},
            })
        self._group_sizes = tuple(group_sizes.items())
        self._renderer: Renderer | None = None
        # Per camera channel a delay line whose oldest frame is what the channel shows.
        self._frames: dict[str, deque[np.ndarray]] = {}
        self._control_steps = 0
        self._last_action = np.zeros(model.nu)
        # The per-step path, resolved once: the action, validated here, goes to the task's
        # command path with the wrappers' unchecked advance; the observation sensors are read by
        # one prepared gather (noise added by the wrappers' readers).
        self._advance = sim.advance
        self._read_sensors = sim.sensor_reader(self.observation_sensors)
        self._action_shape = self.action_space.shape
        self._mjdata = self._simulation.data

    def _simulation_of(self, cfg: EnvConfig):
        """The model (sensor delays applied) and the simulation with the config's noise
        wrappers, after checking what the config names against the model."""
        delays = {name: cfg.observation_delay for name in self.observation_sensors} if cfg.observation_delay else {}
        try:
            model = load_model(self.model_name, sensor_delays=delays)
        except ModelError as error:
            raise ModelError(f"{type(cfg).__name__}.observation_delay = {cfg.observation_delay:g} s: {error}"
                             if delays else str(error)) from None
        if model.nq != model.nv:
            raise NotImplementedError("MujocoEnv assumes qpos and qvel have the same size (no free/ball joints)")
        try:
            sim = Simulation(model, 1.0 / cfg.control_rate_hz)
        except ValueError as error:  # the rate does not divide the physics rate
            raise ValueError(f"{type(cfg).__name__}.control_rate_hz: {error}") from None
        cameras = [sim.model.camera(i).name for i in range(sim.model.ncam)]
        if cfg.render_camera and cfg.render_camera not in cameras:
            raise ValueError(f"{type(cfg).__name__}.render_camera {cfg.render_camera!r} is not a camera of "
                             f"{self.model_name}; cameras: {cameras}")
        n_actuators = model.nu
        if np.size(cfg.actuator_noise_std) not in (1, n_actuators):
            raise ValueError(f"{type(cfg).__name__}.actuator_noise_std has {np.size(cfg.actuator_noise_std)} entries; "
                             f"give one number or one per actuator ({n_actuators})")
        unknown_noise = sorted(set(cfg.sensor_noise_std) - set(self.observation_sensors))
        if unknown_noise:
            raise ValueError(f"sensor_noise_std names {unknown_noise}; observation sensors: {list(self.observation_sensors)}")
        if any(s > 0 for s in cfg.sensor_noise_std.values()):
            sim = SensorNoise(sim, cfg.sensor_noise_std)
        if np.any(np.asarray(cfg.actuator_noise_std) > 0):
            sim = ActuatorNoise(sim, cfg.actuator_noise_std)
        if any(s > 0 for s in cfg.disturbance_std.values()):
            sim = ForceDisturbance(sim, cfg.disturbance_std)
        return model, sim

    def _camera_frame_intervals(self, model) -> tuple[int, ...]:
        """Control steps per frame of each camera channel, after checking the camera exists,
        its frame fits the off-screen buffer and its rate divides the control rate."""
        cameras = self._simulation.camera_names
        offw, offh = model.vis.global_.offwidth, model.vis.global_.offheight
        for camera in self.observation_cameras:
            if camera.name not in cameras:
                raise ValueError(f"Camera channel {camera.name!r}: model {self.model_name!r} has no such camera; "
                                 f"cameras: {list(cameras)}")
            if camera.width > offw or camera.height > offh:
                raise ValueError(f"Camera channel {camera.name!r}: frame {camera.width}x{camera.height} exceeds the "
                                 f"model's off-screen buffer {offw}x{offh} (<visual><global offwidth offheight>)")
        return tuple(c.frame_interval(self.config.control_rate_hz) for c in self.observation_cameras)

    def config_overrides(self) -> dict[str, Any]:
        """The config fields that differ from ``config_class()``'s defaults, as JSON values
        (tuples as lists, mappings as objects): the keyword arguments that make this env
        again (``lab.make(env_id, **overrides)``, or a Gymnasium ``EnvSpec``'s ``kwargs``).

        Raises:
            TypeError: if a differing field holds a value JSON cannot carry.
        """
        default = self.config_class()
        overrides = {}
        for f in dataclasses.fields(self.config):
            value = _json_form(getattr(self.config, f.name), f.name)
            if value != _json_form(getattr(default, f.name), f.name):
                overrides[f.name] = value
        return overrides

    # ------------------------------------------------------------- state maps
    @property
    def dt(self) -> float:
        return self._simulation.control_dt

    @property
    def control_steps(self) -> int:
        """Control steps taken since the last reset."""
        return self._control_steps

    @property
    def last_action(self) -> np.ndarray:
        """The action the actuators executed at the last step (zeros after a reset), a copy."""
        return self._last_action.copy()

    def state(self) -> np.ndarray:
        """The true task state (noise-free, undelayed), in ``state_names`` order, the
        ``wrapped_states`` wrapped to [-pi, pi)."""
        return np.array(self.task.state(self.physics))

    def qpos_qvel(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The joint positions and velocities of task state ``state`` (the task's map), after
        checking its shape and finiteness."""
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (len(self.state_names),):
            raise ValueError(f"state must have shape ({len(self.state_names)},) {self.state_names}, got {state.shape}")
        if not np.all(np.isfinite(state)):
            raise ValueError(f"state must be finite, got {state}")
        return self.task.qpos_qvel(state, self.physics)

    def linearize(self, state: np.ndarray, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Discrete-time ``(A, B)`` of one control step about ``(state, action)``, in task coordinates.

        Computed on a fresh noise- and delay-free copy of the model (MuJoCo's finite
        differences do not support sensor delays), so the running episode is untouched.
        """
        if self.task.not_linearizable:
            raise NotImplementedError(self.task.not_linearizable)
        physics = Simulation(load_model(self.model_name), self.dt)
        qpos, qvel = self.qpos_qvel(state)
        physics.reset(qpos=qpos, qvel=qvel)
        A, B = physics.linearize(np.atleast_1d(np.asarray(action, dtype=np.float64)))
        idx = list(self.state_index)
        return A[np.ix_(idx, idx)], B[idx, :]

    # --------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode; ``options={"state": s}`` starts from task state ``s`` exactly."""
        super().reset(seed=seed)
        options = options or {}
        if not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a dict such as {{'state': s}}, got {options!r}")
        unknown = sorted(set(options) - {"state"})
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; supported: ['state']")
        self.task.before_reset(self.physics)
        state = options["state"] if "state" in options else self.task.initial_state(self.np_random)
        qpos, qvel = self.qpos_qvel(state)
        self.sim.reset(qpos=qpos, qvel=qvel, rng=self.np_random)
        self._last_action = np.zeros(self._simulation.model.nu)
        self._control_steps = 0
        if self.observation_cameras:
            rate, delay = self.config.control_rate_hz, self.config.observation_delay
            for camera in self.observation_cameras:
                # The world existed before t = 0: a delayed channel first shows the initial frame.
                frame = self.task.render_camera(camera, self.physics)
                self._frames[camera.name] = deque([frame] * (camera.delay_frames(delay, rate) + 1))
        observation, info = self._observation(), self._info()
        self.task.after_reset(self.physics)
        return observation, info

    def step(self, action):
        if action is None:  # np.asarray(None, float) is nan: say what was given
            raise ValueError(f"action is None; give an array of shape {self.action_space.shape}")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self._action_shape:
            action = action.reshape(-1)  # a scalar or a (1, nu) row is taken as the (nu,) vector
            if action.shape != self._action_shape:
                raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        if not all(map(math.isfinite, action.tolist())):
            bad = np.flatnonzero(~np.isfinite(action))
            raise ValueError(f"action[{bad[0]}] is {action[bad[0]]}; actions must be finite")
        task = self.task
        try:
            task.apply(action, self.physics, self._advance, self.np_random)
        except SimulationError as error:
            suspect = self._divergence_suspect()
            raise (error.blaming(suspect) if suspect else error) from None
        self._control_steps += 1
        if self.observation_cameras:
            for camera, interval in zip(self.observation_cameras, self._frame_intervals):
                if self._control_steps % interval == 0:
                    line = self._frames[camera.name]
                    line.append(task.render_camera(camera, self.physics))
                    line.popleft()
        executed = self._simulation.executed_ctrl()
        self._last_action = executed
        values = task.state(self.physics)
        if not all(map(math.isfinite, values)):  # a task's own state map can fail where the physics did not
            bad = next(name for name, v in zip(self.state_names, values) if not math.isfinite(v))
            raise SimulationError(f"{type(task).__name__}'s task state became non-finite", time=self._mjdata.time,
                                  quantity=bad)
        state = np.array(values)
        info_state = state.copy()  # info's own copy, whatever the task hooks do with state
        reward = float(task.reward(state, executed))
        terminated = bool(task.failed(state))
        return self._observation(), reward, terminated, False, self._info(info_state)

    def _divergence_suspect(self) -> str:
        """The config setting most likely to blame for a divergence, named with its value: of
        the settings changed from their defaults, the unmeasured forces first, then the
        actuator noise, then the task's own (what ``render_*`` and sensor noise set cannot
        move the physics); empty if every physical setting is the default."""
        config, default = self.config, type(self.config)()
        harmless = {"sensor_noise_std", "render_camera", "render_width", "render_height", "episode_seconds"}
        changed = [f.name for f in dataclasses.fields(config)
                   if f.name not in harmless and not _same_setting(getattr(config, f.name), getattr(default, f.name))]
        if not changed:
            return ""
        first = {"disturbance_std": 0, "actuator_noise_std": 1}
        changed.sort(key=lambda name: first.get(name, 2))
        others = f" (also changed: {', '.join(changed[1:])})" if len(changed) > 1 else ""
        return f"the setting most likely to blame: {type(config).__name__}.{changed[0]} = {getattr(config, changed[0])!r}{others}"

    # ------------------------------------------------------------ native steps
    def native_plant(self, capacity: int) -> NativePlant | None:
        """This env's physics packed for compiled steps (``lab.sim.native``), with room for
        ``capacity`` steps, from the state the env is in (call after ``reset``); ``None`` where
        a step needs Python: noise wrappers, camera channels, or a task that does not say it
        ``supports_native``. ``lab.rollout.rollout`` uses it when the policy can run natively
        too; ``end_native`` closes the run."""
        if self.sim is not self._simulation or self.observation_cameras or not self.task.supports_native:
            return None
        from lab.sim.native import NativePlant  # numba and the compiled step load only when asked for

        simulation = self._simulation
        return NativePlant.of(simulation, observation_index=simulation.sensor_index(self.observation_sensors),
                              observation_wrap=self.task.observation_wraps, state_index=self.state_index,
                              state_wrap=self.task.state_wraps, observation=self._observation(), capacity=capacity)

    def end_native(self, plant: NativePlant, steps: int) -> float:
        """Account for the first ``steps`` steps ``plant`` took, as ``step`` would have (its
        step count and last action), and return the sum of their rewards in the order ``step``
        would have paid them: ``reward`` of each step's resulting state and executed action
        (copies; ``reward`` must depend on nothing else, as ``step`` promises its callers)."""
        self._control_steps += steps
        if steps:
            self._last_action = plant.actions[steps - 1].copy()
        total = 0.0
        for k in range(steps):
            after = plant.states[k + 1].copy() if k + 1 < plant.steps else self.state()
            total += float(self.task.reward(after, plant.actions[k].copy()))
        return total

    def _observation(self) -> np.ndarray | dict[str, np.ndarray]:
        vector = self.task.observe(self.physics, self._read_sensors, self.np_random)
        if type(vector) is not np.ndarray or vector.dtype != np.float64:
            vector = vector.astype(np.float64)
        if not self.observation_cameras:
            return vector
        observation, start = {}, 0
        for name, size in self._group_sizes:
            observation[name] = vector[start : start + size].copy()
            start += size
        for camera in self.observation_cameras:
            observation[camera.name] = self._frames[camera.name][0].copy()  # the caller may write into it
        return {key: observation[key] for key in self.observation_space.spaces}

    def _info(self, state: np.ndarray | None = None) -> dict[str, Any]:
        """The step's info; ``state``: a fresh copy of this step's ``state()`` if the caller
        has one already (taken as the info's own), else read here; then the task's entries."""
        info = {"time": self._mjdata.time, "state": self.state() if state is None else state,
                "executed_action": self._last_action.copy()}
        self.task.info(info, self.physics)
        return info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = Renderer(self._simulation.model, self.config.render_width, self.config.render_height)
        camera = self.config.render_camera or (self._renderer.camera_names[0] if self._renderer.camera_names else -1)
        return self._renderer.render(self._simulation.data, camera)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.physics.close()
        self._frames.clear()


def _same_setting(a: Any, b: Any) -> bool:
    try:
        return bool(np.all(np.asarray(a) == np.asarray(b))) if not isinstance(a, Mapping) else a == b
    except (TypeError, ValueError):
        return a == b


def _json_form(value: Any, name: str) -> Any:
    """``value`` as JSON would carry it (tuples and arrays as lists), or a TypeError naming the field."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise TypeError(f"config field {name} is {value}; JSON carries finite numbers only")
        return value
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_json_form(v, f"{name}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        bad = [k for k in value if not isinstance(k, str)]
        if bad:
            raise TypeError(f"config field {name} has key {bad[0]!r}; JSON objects have string keys")
        return {k: _json_form(v, f"{name}[{k!r}]") for k, v in value.items()}
    raise TypeError(f"config field {name} is a {type(value).__name__}, which JSON cannot carry")


def _check_number(where: str, value: Any, kind: str) -> None:
    if kind == "angle-spread":
        try:
            check_number(value, where, lower=0, upper=math.pi)
        except ValueError:
            raise ValueError(f"{where} must be an angle from 0 to pi (the half-width of a uniform start on the "
                             f"circle), got {value!r}") from None
        return
    check_number(value, where, lower=None if kind == "finite" else 0, lower_open=kind == "positive")


def _from_json_form(config: EnvConfig, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Overrides with lists turned back into tuples where the field's value is a tuple (a
    config that came through JSON, e.g. a Minari dataset's env spec, stays what it was)."""
    fixed = dict(overrides)
    for key, value in overrides.items():
        if isinstance(value, list) and isinstance(getattr(config, key), tuple):
            fixed[key] = tuple(value)
    return fixed
