"""A domain's task: the public contract ``MujocoEnv`` runs (dm_control's Physics/Task split).

A task declares what the env is (its MJCF model, config class, observation channels, the
action's names and units, the task state's names and where they come from) and implements
the hooks below; ``MujocoEnv`` owns the simulation, the noise wrappers, the spaces, the
camera frames' delay lines and the Gymnasium API, and calls the hooks and nothing else of the
task. Every hook has a default that fits a task whose state is a pick from MuJoCo's
``[qpos, qvel]`` and whose action drives the model's actuators:

- ``initial_state(rng)``: the task state an episode starts from (required);
- ``reward(state, action)`` (required) and ``failed(state)``: of a step's resulting state
  and executed action;
- ``qpos_qvel(state, physics)``: the joint positions and velocities of a task state (the env
  checks its shape and finiteness first);
- ``state(physics)``: the true task state, as Python floats;
- ``apply(action, physics, advance, rng)``: the command path of one control step; the
  default is ``advance(action)`` (the config's noise wrappers, then the actuators);
- ``observe(physics, read_sensors, rng)``: the observation vector; the default reads the
  sensors and wraps the angles named in ``wrapped_observations``;
- ``render_camera(camera, physics)``: a camera channel's frame (``physics.render``);
- ``before_reset(physics)`` / ``after_reset(physics)``: around a reset (the latter after the
  first observation);
- ``info(info, physics)``: adds the task's entries to a step's info dict.

``supports_native`` says, explicitly, whether the compiled step (``lab.sim.native``) may run
the task: only a task that keeps the defaults of ``qpos_qvel``, ``state``, ``apply``,
``observe`` and ``failed`` (a native plant has no terminal states) and has no cameras.
"""

from __future__ import annotations

import operator
from typing import TYPE_CHECKING, Any, Callable, ClassVar

import numpy as np

from lab.angles import wrap_float
from lab.envs.channels import Camera, Sensors
from lab.envs.physics import Physics

if TYPE_CHECKING:
    import gymnasium as gym

    from lab.envs.base import EnvConfig


class Task:
    """Base of the domains' tasks; see the module docstring for the contract."""

    model_name: ClassVar[str]
    config_class: ClassVar[type[EnvConfig]]
    physics_class: ClassVar[type[Physics]] = Physics
    observation_channels: ClassVar[tuple[Sensors | Camera, ...]]
    action_names: ClassVar[tuple[str, ...]]
    action_units: ClassVar[tuple[str, ...]]
    # The task state, in order, and (for the default state and qpos_qvel) its indices into
    # MuJoCo's [qpos, qvel] vector.
    state_names: ClassVar[tuple[str, ...]]
    state_index: ClassVar[tuple[int, ...]]
    # The state coordinates and observation labels that are angles, wrapped to [-pi, pi).
    wrapped_states: ClassVar[tuple[str, ...]] = ()
    wrapped_observations: ClassVar[tuple[str, ...]] = ()
    supports_native: ClassVar[bool] = False
    # Why ``MujocoEnv.linearize`` cannot linearise this task, if it cannot (None: it can).
    not_linearizable: ClassVar[str | None] = None
    # Derived from the declarations above (see __init_subclass__).
    observation_sensors: ClassVar[tuple[str, ...]]
    observation_names: ClassVar[tuple[str, ...]]
    sensor_groups: ClassVar[dict[str, tuple[str, ...]]]  # group name -> its labels, in order
    observation_cameras: ClassVar[tuple[Camera, ...]]
    units: ClassVar[dict[str, str]]
    state_wraps: ClassVar[tuple[bool, ...]]
    observation_wraps: ClassVar[tuple[bool, ...]]

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        channels = cls.__dict__.get("observation_channels")
        if channels is None:  # an intermediate class declares none
            return
        channels = tuple(channels)
        strange = [c for c in channels if not isinstance(c, (Sensors, Camera))]
        if strange or not channels:
            raise TypeError(f"{cls.__name__}.observation_channels must be Sensors and Camera channels (at least one), "
                            f"got {list(channels)}")
        names = [c.name for c in channels]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise TypeError(f"{cls.__name__}.observation_channels repeats the channel names {repeated}")
        groups = [c for c in channels if isinstance(c, Sensors)]
        cls.observation_sensors = tuple(s for g in groups for s in g.sensors)
        cls.observation_names = tuple(label for g in groups for label in g.labels)
        cls.sensor_groups = {g.name: tuple(g.labels) for g in groups}
        cls.observation_cameras = tuple(c for c in channels if isinstance(c, Camera))
        cls.units = {**{label: unit for g in groups for label, unit in zip(g.labels, g.units)},
                     **dict(zip(cls.action_names, cls.action_units))}
        for declared, names in (("wrapped_states", cls.state_names), ("wrapped_observations", cls.observation_names)):
            unknown = sorted(set(getattr(cls, declared)) - set(names))
            if unknown:
                raise TypeError(f"{cls.__name__}.{declared} names {unknown}, which are not among {list(names)}")
        accessors = cls.physics_class.state_accessors
        if accessors and len(accessors) != len(cls.state_names):
            raise TypeError(f"{cls.physics_class.__name__}.state_accessors names {len(accessors)} accessors for "
                            f"{cls.__name__}'s {len(cls.state_names)} state coordinates")
        cls.state_wraps = tuple(name in cls.wrapped_states for name in cls.state_names)
        cls.observation_wraps = tuple(name in cls.wrapped_observations for name in cls.observation_names)

    def __init__(self, config: EnvConfig, physics: Physics) -> None:
        """The task of an env with ``config`` over ``physics`` (the env's, noise-free). A
        task that changes the model (a pole's length, a forest) does so here."""
        self.config = config
        self.physics = physics  # for hooks that take no physics (reward, failed)
        self.dt = physics.control_dt
        # The default state's pick, resolved once: the true state from [qpos, qvel] as Python
        # floats (exact; cached views into MjData, whose arrays never move), angles wrapped.
        pick = operator.itemgetter(*self.state_index)
        self._state_pick = pick if len(self.state_index) > 1 else (lambda values: (pick(values),))
        self._state_wrap_index = tuple(i for i, wrapped in enumerate(self.state_wraps) if wrapped)
        self._observation_wrap_index = tuple(i for i, wrapped in enumerate(self.observation_wraps) if wrapped)
        self._qpos_view, self._qvel_view = physics.data.qpos, physics.data.qvel

    # ------------------------------------------------------------------- required
    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """A task state (``state_names`` order) to start an episode from."""
        raise NotImplementedError

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        """The reward of a step that ended in ``state`` (the true task state) having executed
        ``action``; it must depend on nothing else (a native run pays it afterwards)."""
        raise NotImplementedError

    # --------------------------------------------------------- hooks with defaults
    def failed(self, state: np.ndarray) -> bool:
        """True when the episode has ended in failure (a terminal state)."""
        return False

    def action_space(self, physics: Physics) -> gym.spaces.Box | None:
        """The action space; None: the actuators' control ranges."""
        return None

    def qpos_qvel(self, state: np.ndarray, physics: Physics) -> tuple[np.ndarray, np.ndarray]:
        """The joint positions and velocities of task state ``state`` (checked by the env:
        the right shape, finite): the model's home keyframe with the state's coordinates set."""
        model = physics.model
        full = np.concatenate([model.key("home").qpos, model.key("home").qvel])
        full[list(self.state_index)] = state
        return full[: model.nq], full[model.nq :]

    def state(self, physics: Physics) -> tuple[float, ...] | list[float]:
        """The true task state (noise-free, undelayed) as Python floats, in ``state_names``
        order, the ``wrapped_states`` wrapped to [-pi, pi)."""
        values = self._state_pick(self._qpos_view.tolist() + self._qvel_view.tolist())
        if self._state_wrap_index:
            values = list(values)
            for i in self._state_wrap_index:
                values[i] = wrap_float(values[i])
        return values

    def apply(self, action: np.ndarray, physics: Physics, advance: Callable[[np.ndarray], None],
              rng: np.random.Generator) -> None:
        """One control step of the checked ``action``: ``advance`` sends it through the
        config's noise wrappers to the actuators for one control period."""
        advance(action)

    def observe(self, physics: Physics, read_sensors: Callable[[], np.ndarray], rng: np.random.Generator) -> np.ndarray:
        """The observation vector: the sensor groups' readings (``read_sensors()``, noise
        added by the wrappers) with the ``wrapped_observations`` wrapped to [-pi, pi)."""
        readings = read_sensors()
        if not self._observation_wrap_index:
            return readings
        readings = readings.copy()
        for i in self._observation_wrap_index:
            readings[i] = wrap_float(readings.item(i))
        return readings

    def render_camera(self, camera: Camera, physics: Physics) -> np.ndarray:
        """The frame of camera channel ``camera``, rendered from the noise-free physics."""
        return physics.render(camera)

    def before_reset(self, physics: Physics) -> None:
        """Called at the start of every reset, before the start state is set."""

    def after_reset(self, physics: Physics) -> None:
        """Called at the end of every reset, after its observation and info are made."""

    def info(self, info: dict[str, Any], physics: Physics) -> None:
        """Add the task's entries to a step's (or reset's) ``info``, in place; ``info["state"]``
        is the step's state, the info's own copy."""

