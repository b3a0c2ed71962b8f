"""Seeded Gaussian sensor and actuator noise, as thin wrappers around a ``Simulation``.

Wrappers compose (``ActuatorNoise(SensorNoise(sim, ...), ...)``) and forward everything they
do not change to the simulation inside. Each takes its random draws from the generator passed
to ``reset(rng=...)``, so an environment seeded once makes every draw reproducible.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from lab.sim.simulation import Simulation


class SimulationWrapper:
    """Forwards every attribute to the wrapped simulation; subclasses override a few."""

    def __init__(self, sim: Simulation | SimulationWrapper):
        self.sim = sim
        self._rng: np.random.Generator | None = None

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
        self._noise: dict[str, np.ndarray] = {}

    def _draw(self) -> None:
        self._noise = {name: s * self.rng.standard_normal(self._dims[name]) for name, s in self.std.items() if s > 0}

    def reset(self, *, rng: np.random.Generator | None = None, **kwargs) -> None:
        super().reset(rng=rng, **kwargs)
        self._draw()

    def step(self, ctrl: Sequence[float]) -> None:
        self.sim.step(ctrl)
        self._draw()

    def sensor(self, name: str) -> np.ndarray:
        reading = self.sim.sensor(name)
        noise = self._noise.get(name)
        return reading if noise is None else reading + noise

    def sensors(self, names: Sequence[str]) -> np.ndarray:
        return np.concatenate([self.sensor(n) for n in names]) if names else np.zeros(0)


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

    def step(self, ctrl: Sequence[float]) -> None:
        ctrl = np.asarray(ctrl, dtype=np.float64)
        # Draw even when std is zero so the random stream does not depend on the noise level.
        self.sim.step(ctrl + self.std * self.rng.standard_normal(self.sim.nu))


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

    def reset(self, *, rng: np.random.Generator | None = None, **kwargs) -> None:
        super().reset(rng=rng, **kwargs)
        self.unwrapped.data.qfrc_applied[:] = 0.0

    def step(self, ctrl: Sequence[float]) -> None:
        applied = self.unwrapped.data.qfrc_applied
        applied[self.dofs] = self.scales * self.rng.standard_normal(len(self.dofs))
        self.sim.step(ctrl)
