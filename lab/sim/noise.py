"""Seeded Gaussian sensor and actuator noise, as thin wrappers around a ``Simulation``.

Wrappers compose (``ActuatorNoise(SensorNoise(sim, ...), ...)``) and forward everything they
do not change to the simulation inside. Each takes its random draws from the generator passed
to ``reset(rng=...)``, so an environment seeded once makes every draw reproducible.

As on ``Simulation``, ``step`` checks the command once and calls ``advance`` (unchecked), and
``sensor_reader(names)`` builds a reader for a fixed list of sensors; a wrapper changes the
stepping by overriding ``advance`` and the readings by overriding ``sensor``, ``sensors`` and
``sensor_reader`` (a subclass overriding only ``step``, or only ``sensor``/``sensors``, is
refused at class creation: the env layer would bypass it).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from lab.sim.simulation import Simulation, _checked_vector


class SimulationWrapper:
    """Forwards every attribute to the wrapped simulation; subclasses override a few."""

    def __init__(self, sim: Simulation | SimulationWrapper):
        self.sim = sim
        self._rng: np.random.Generator | None = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # The env layer calls advance and sensor_reader: a wrapper that changed only step or
        # sensors would be bypassed silently, so refuse it with the fix.
        if "step" in cls.__dict__ and "advance" not in cls.__dict__:
            raise TypeError(f"{cls.__name__}: override advance(ctrl) (the unchecked step), not step")
        if {"sensor", "sensors"} & set(cls.__dict__) and "sensor_reader" not in cls.__dict__:
            raise TypeError(f"{cls.__name__}: overriding sensor/sensors needs sensor_reader(names) too")

    def step(self, ctrl: Sequence[float]) -> None:
        """Hold ``ctrl`` for one control period (checked, then ``advance``)."""
        self.advance(_checked_vector(ctrl, self.unwrapped.model.nu, "action"))

    def advance(self, ctrl: np.ndarray) -> None:
        self.sim.advance(ctrl)

    def sensor_reader(self, names: Sequence[str]) -> Callable[[], np.ndarray]:
        return self.sim.sensor_reader(names)

    def __getattr__(self, name):
        # Only called for attributes not found on the wrapper itself.
        return getattr(self.sim, name)

    @property
    def unwrapped(self) -> Simulation:
        inner = self.sim
        return inner.unwrapped if isinstance(inner, SimulationWrapper) else inner

    def reset(self, *, rng: np.random.Generator | None = None, **kwargs) -> None:
        self._rng = rng if rng is not None else np.random.default_rng()
        self.sim.reset(rng=rng, **kwargs)

    @property
    def rng(self) -> np.random.Generator:
        if self._rng is None:
            raise RuntimeError(f"{type(self).__name__}: call reset(rng=...) before stepping")
        return self._rng


def _non_negative(value: float, what: str) -> float:
    value = float(value)
    if not (np.isfinite(value) and value >= 0):
        raise ValueError(f"{what} must be finite and >= 0, got {value}")
    return value


class SensorNoise(SimulationWrapper):
    """Adds zero-mean Gaussian noise to named sensors.

    One draw per sensor per control step (and at reset): repeated reads within a step agree,
    as a real sample would.

    Args:
        sim: the simulation (or wrapper) to read from.
        std: standard deviation per sensor name, in that sensor's units.
    """

    def __init__(self, sim: Simulation | SimulationWrapper, std: Mapping[str, float]):
        super().__init__(sim)
        unknown = sorted(set(std) - set(sim.sensor_names))
        if unknown:
            raise KeyError(f"SensorNoise: no sensors named {unknown}; sensors: {list(sim.sensor_names)}")
        self.std = {name: _non_negative(s, f"noise std of sensor {name!r}") for name, s in std.items()}
        self._dims = {name: sim.sensor(name).shape for name in std}
        # One draw per step for all noisy sensors at once, in ``std`` order: the generator
        # gives the same numbers as one draw per sensor in that order.
        self._spans: dict[str, slice] = {}
        scales, start = [], 0
        for name, s in self.std.items():
            if s > 0:
                size = int(np.prod(self._dims[name]))
                self._spans[name] = slice(start, start + size)
                scales += [s] * size
                start += size
        self._scales = np.asarray(scales, dtype=np.float64)
        self._noise = np.zeros(start)

    def _draw(self) -> None:
        noise = self.rng.standard_normal(self._scales.size)
        noise *= self._scales  # s * z, as drawn per sensor
        self._noise = noise

    def reset(self, *, rng: np.random.Generator | None = None, **kwargs) -> None:
        super().reset(rng=rng, **kwargs)
        self._draw()

    def advance(self, ctrl: np.ndarray) -> None:
        self.sim.advance(ctrl)
        self._draw()

    def sensor(self, name: str) -> np.ndarray:
        reading = self.sim.sensor(name)
        span = self._spans.get(name)
        return reading if span is None else reading + self._noise[span].reshape(self._dims[name])

    def sensors(self, names: Sequence[str]) -> np.ndarray:
        return np.concatenate([self.sensor(n) for n in names]) if names else np.zeros(0)

    def sensor_reader(self, names: Sequence[str]) -> Callable[[], np.ndarray]:
        """Like ``sensors(names)`` (the same sums, bit for bit) with the look-ups done once."""
        inner = self.sim.sensor_reader(names)
        positions, sources, start = [], [], 0
        for name in names:
            size = int(np.prod(self.sim.sensor(name).shape))
            span = self._spans.get(name)
            if span is not None:
                positions += range(start, start + size)
                sources += range(span.start, span.stop)
            start += size
        if not positions:
            return inner
        if positions == list(range(start)):  # every reading noisy: one vector add
            if sources == list(range(self._scales.size)):
                def read_all() -> np.ndarray:
                    readings = inner()
                    readings += self._noise
                    return readings
                return read_all
            source_index = np.asarray(sources, dtype=np.intp)

            def read_all_gathered() -> np.ndarray:
                readings = inner()
                readings += self._noise.take(source_index)
                return readings
            return read_all_gathered
        position_index = np.asarray(positions, dtype=np.intp)
        source_index = np.asarray(sources, dtype=np.intp)

        def read_some() -> np.ndarray:
            readings = inner()
            readings[position_index] += self._noise.take(source_index)
            return readings
        return read_some


class ActuatorNoise(SimulationWrapper):
    """Executes ``ctrl + std * n`` with ``n ~ N(0, I)`` drawn once per control step.

    Models a demonstrator or a robot that does not execute its commands exactly. The command
    actually applied (after noise and MuJoCo's ``ctrlrange`` clamp) is ``executed_ctrl()``.

    Args:
        sim: the simulation (or wrapper) to drive.
        std: standard deviation per actuator (scalar for all), in the actuators' units.
    """

    def __init__(self, sim: Simulation | SimulationWrapper, std: float | Sequence[float]):
        super().__init__(sim)
        std_arr = np.asarray(std, dtype=np.float64)
        if std_arr.ndim > 1 or std_arr.size not in (1, sim.nu):
            raise ValueError(f"actuator noise std must be a scalar or {sim.nu} values (one per actuator), "
                             f"got shape {std_arr.shape}")
        std_arr = np.broadcast_to(std_arr.reshape(-1), (sim.nu,)).copy()
        for i, s in enumerate(std_arr):
            _non_negative(s, f"actuator noise std[{i}]")
        self.std = std_arr

    def advance(self, ctrl: np.ndarray) -> None:
        # Draw even when std is zero so the random stream does not depend on the noise level.
        noise = self.rng.standard_normal(self.std.size)
        noise *= self.std
        noise += ctrl  # ctrl + std * n
        self.sim.advance(noise)


class ForceDisturbance(SimulationWrapper):
    """An unmeasured Gaussian generalised force on named joints, redrawn every control step.

    Process noise proper: unlike ``ActuatorNoise`` it never shows in ``executed_ctrl()``, so
    neither a recorded demonstration nor a learner sees it (wind on the cart, not a sloppy hand).

    Args:
        sim: the simulation (or wrapper) to disturb.
        std: standard deviation per joint name, in the joint's force units (N or N m).
    """

    def __init__(self, sim: Simulation | SimulationWrapper, std: Mapping[str, float]):
        super().__init__(sim)
        model = sim.unwrapped.model
        self.dofs, self.scales = [], []
        for joint, s in std.items():
            try:
                dof = int(model.joint(joint).dofadr[0])
            except KeyError:
                raise KeyError(f"ForceDisturbance: no joint named {joint!r}; joints: {list(sim.joint_names)}") from None
            self.dofs.append(dof)
            self.scales.append(_non_negative(s, f"disturbance std of joint {joint!r}"))
        self.scales = np.asarray(self.scales)
        self._n = len(self.dofs)
        self._dof_index = np.asarray(self.dofs, dtype=np.intp)
        self._applied = self.unwrapped.data.qfrc_applied  # a view; MjData's arrays never move

    def reset(self, *, rng: np.random.Generator | None = None, **kwargs) -> None:
        super().reset(rng=rng, **kwargs)
        self.unwrapped.data.qfrc_applied[:] = 0.0

    def advance(self, ctrl: np.ndarray) -> None:
        self._applied[self._dof_index] = self.scales * self.rng.standard_normal(self._n)
        self.sim.advance(ctrl)
