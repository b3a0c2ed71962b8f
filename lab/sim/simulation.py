"""Control-rate stepping of a compiled MuJoCo model, with divergence checks.

A ``Simulation`` advances physics in blocks of ``n_substeps`` timesteps per control step,
holding the command constant (zero-order hold), and refuses to hide a blow-up: every MuJoCo
warning and every non-finite position or velocity raises ``SimulationError``.

The per-step path is kept lean (the env layer calls it at the control rate): ``step``
validates the command once and calls ``advance``, which writes it into a cached view of
``MjData.ctrl``, runs the ``n_substeps`` physics steps (see ``split_steps``) and checks
divergence on Python lists of the warning counters and the state (no numpy reductions on the
hot path). ``sensor_reader(names)`` returns a function reading a fixed list of sensors
by one gather from ``sensordata``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import mujoco
import numpy as np

from lab.sim.errors import SimulationError
from lab.sim.model import load_model

# Relative slack when checking that the control period is a whole number of physics steps:
# 60 Hz on a 1/600 s timestep gives 10.000000000000002 in floating point.
_RATIO_TOLERANCE = 1e-9


def substeps_per_control_step(control_dt: float, timestep: float) -> int:
    """Physics steps per control step; refuses a control period that is not a whole multiple."""
    if not (np.isfinite(control_dt) and control_dt > 0):
        raise ValueError(f"control period must be a positive finite number of seconds, got {control_dt}")
    ratio = control_dt / timestep
    n = round(ratio)
    if n < 1 or abs(ratio - n) > _RATIO_TOLERANCE * max(1.0, ratio):
        raise ValueError(
            f"control rate {1 / control_dt:.6g} Hz (period {control_dt:.6g} s) is not an integer "
            f"multiple of the physics timestep {timestep:.6g} s (ratio {ratio:.6g}); "
            f"use a rate that divides {1 / timestep:.6g} Hz"
        )
    return n


class Simulation:
    """A MuJoCo model stepped at a control rate.

    Args:
        model: a compiled ``MjModel`` (see ``lab.sim.load_model``).
        control_dt: control period in seconds; must be a whole multiple of the model's timestep.
    """

    def __init__(self, model: mujoco.MjModel, control_dt: float):
        self.model = model
        self.data = mujoco.MjData(model)
        self.control_dt = float(control_dt)
        self.n_substeps = substeps_per_control_step(self.control_dt, model.opt.timestep)
        self.split_steps = split_steps(model)
        # Cached views into MjData (its arrays never move): reading them is then free of
        # pybind attribute look-ups on the hot path.
        self._ctrl = self.data.ctrl
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        self._warning_counts = self.data.warning.number
        self._warnings_seen = self._warning_counts.tolist()  # per-warning counts at the last reset
        self.sensor_names = tuple(model.sensor(i).name for i in range(model.nsensor))
        self.joint_names = tuple(model.joint(i).name for i in range(model.njnt))
        self.camera_names = tuple(model.camera(i).name for i in range(model.ncam))
        lo, hi = model.actuator_ctrlrange.T
        limited = model.actuator_ctrllimited.astype(bool)
        self.ctrl_low = np.where(limited, lo, -np.inf)
        self.ctrl_high = np.where(limited, hi, np.inf)

    @classmethod
    def from_name(
        cls,
        name: str,
        *,
        control_rate_hz: float,
        sensor_delays: Mapping[str, float] | None = None,
    ) -> Simulation:
        """Load a domain's MJCF by name and step it at ``control_rate_hz``."""
        if not (np.isfinite(control_rate_hz) and control_rate_hz > 0):
            raise ValueError(f"control_rate_hz must be positive and finite, got {control_rate_hz}")
        return cls(load_model(name, sensor_delays=sensor_delays), 1.0 / control_rate_hz)

    # ------------------------------------------------------------------ state
    @property
    def unwrapped(self) -> Simulation:
        """The simulation itself (wrappers return the innermost simulation)."""
        return self

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def nu(self) -> int:
        return self.model.nu

    def qpos(self) -> np.ndarray:
        return self.data.qpos.copy()

    def qvel(self) -> np.ndarray:
        return self.data.qvel.copy()

    def reset(
        self,
        *,
        qpos: Sequence[float] | None = None,
        qvel: Sequence[float] | None = None,
        keyframe: str | None = "home",
        rng: np.random.Generator | None = None,
    ) -> None:
        """Reset to a keyframe (default ``home``), then override ``qpos``/``qvel`` if given.

        ``rng`` is unused here; noise wrappers take their generator from it.
        """
        if keyframe is None:
            mujoco.mj_resetData(self.model, self.data)
        else:
            key = self.model.key(keyframe)  # raises KeyError naming the keyframe
            mujoco.mj_resetDataKeyframe(self.model, self.data, key.id)
        if qpos is not None:
            self.data.qpos[:] = _checked_vector(qpos, self.model.nq, "qpos")
        if qvel is not None:
            self.data.qvel[:] = _checked_vector(qvel, self.model.nv, "qvel")
        mujoco.mj_forward(self.model, self.data)
        self._initialise_sensor_history()
        self._warnings_seen = self._warning_counts.tolist()

    def _initialise_sensor_history(self) -> None:
        # After a reset MuJoCo's history buffers hold zeros, so a delayed sensor would read 0
        # for its first `delay` seconds. The world existed before t = 0: fill the buffer with
        # the initial (undelayed) reading instead, at the times of the preceding physics steps.
        delayed = np.flatnonzero(self.model.sensor_history[:, 0] > 0)
        if delayed.size == 0:
            return
        delays = self.model.sensor_delay.copy()
        self.model.sensor_delay[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        undelayed = self.data.sensordata.copy()
        self.model.sensor_delay[:] = delays
        dt = self.model.opt.timestep
        for i in delayed:
            n, dim = self.model.sensor_history[i, 0], self.model.sensor_dim[i]
            adr, sadr = self.model.sensor_historyadr[i], self.model.sensor_adr[i]
            # Layout per sensor (MuJoCo 4): [interval clock, cursor, times[n], values[n, dim]];
            # the cursor marks the newest sample, the next step writes after it.
            block = self.data.history[adr : adr + 2 + n * (dim + 1)]
            block[1] = n - 1
            block[2 : 2 + n] = self.data.time - dt * np.arange(n, 0, -1)
            block[2 + n :] = np.tile(undelayed[sadr : sadr + dim], n)
        mujoco.mj_forward(self.model, self.data)

    # --------------------------------------------------------------- stepping
    def step(self, ctrl: Sequence[float]) -> None:
        """Hold ``ctrl`` for one control period (``n_substeps`` physics steps)."""
        self.advance(_checked_vector(ctrl, self.model.nu, "action"))

    def advance(self, ctrl: np.ndarray) -> None:
        """``step`` without the argument check: ``ctrl`` must already be a finite float64
        vector of length ``nu`` (the env validates its action once, at the API boundary)."""
        self._ctrl[:] = ctrl
        model, data = self.model, self.data
        if self.split_steps:
            # The first step's position and velocity stages were computed at the end of the
            # last control step (or by reset's forward pass); see ``split_steps``.
            mujoco.mj_step2(model, data)
            if self.n_substeps > 1:
                mujoco.mj_step(model, data, self.n_substeps - 1)
            mujoco.mj_step1(model, data)
        else:
            mujoco.mj_step(model, data, self.n_substeps)
            # mj_step evaluates sensors before integrating, so sensordata would lag one physics
            # step; a forward pass makes readings (and delayed readings) refer to the current time.
            mujoco.mj_forward(model, data)
        self.check_divergence()

    def executed_ctrl(self) -> np.ndarray:
        """The command the actuators actually apply (MuJoCo clamps to ``ctrlrange``)."""
        return _clip(self._ctrl, self.ctrl_low, self.ctrl_high)

    @property
    def warnings_seen(self) -> list[int]:
        """MuJoCo's per-warning counts as this simulation last took note of them (at a reset or
        the last warning it raised), a copy."""
        return list(self._warnings_seen)

    def check_divergence(self) -> None:
        """Raise ``SimulationError`` on any new MuJoCo warning or non-finite state."""
        # (After a split step MuJoCo has checked the final state itself: mj_step1 warns on a
        # non-finite or huge position or velocity, so the warning counters cover it.)
        # Fast path: plain-list comparisons (a handful of small numpy reductions would cost
        # more than the physics step of a small model); the slow path names the fault.
        counts = self._warning_counts.tolist()
        if counts != self._warnings_seen:
            new = [i for i, (c, s) in enumerate(zip(counts, self._warnings_seen)) if c > s]
            if new:
                first = new[0]
                kind = mujoco.mjtWarning(first)
                info = self.data.warning[first].lastinfo
                self._warnings_seen = counts
                raise SimulationError(f"MuJoCo warning {kind.name} (info {info})", time=self.time,
                                      quantity=kind.name)
        if self.split_steps:
            return
        isfinite = math.isfinite
        if not (all(map(isfinite, self._qpos.tolist())) and all(map(isfinite, self._qvel.tolist()))):
            for field in ("qpos", "qvel"):
                values = getattr(self.data, field)
                if not np.isfinite(values).all():
                    bad = int(np.flatnonzero(~np.isfinite(values))[0])
                    raise SimulationError(
                        f"non-finite {field}[{bad}] = {values[bad]}", time=self.time, quantity=f"{field}[{bad}]"
                    )

    # ---------------------------------------------------------------- sensors
    def sensor(self, name: str) -> np.ndarray:
        """A copy of one sensor's reading, by name."""
        try:
            s = self.model.sensor(name)
        except KeyError:
            raise KeyError(f"no sensor named {name!r}; sensors: {list(self.sensor_names)}") from None
        return self.data.sensordata[s.adr[0] : s.adr[0] + s.dim[0]].copy()

    def sensors(self, names: Sequence[str]) -> np.ndarray:
        """Readings of several sensors, concatenated in the given order."""
        return np.concatenate([self.sensor(n) for n in names]) if names else np.zeros(0)

    def sensor_index(self, names: Sequence[str]) -> np.ndarray:
        """Indices into ``sensordata`` of the readings of ``names``, concatenated in order."""
        spans = []
        for name in names:
            try:
                s = self.model.sensor(name)
            except KeyError:
                raise KeyError(f"no sensor named {name!r}; sensors: {list(self.sensor_names)}") from None
            spans.append(np.arange(s.adr[0], s.adr[0] + s.dim[0]))
        return np.concatenate(spans).astype(np.intp) if spans else np.zeros(0, dtype=np.intp)

    def sensor_reader(self, names: Sequence[str]) -> Callable[[], np.ndarray]:
        """A function returning, on each call, a fresh array equal to ``sensors(names)`` (one
        gather from ``sensordata``; the names are looked up once, here)."""
        index = self.sensor_index(names)
        take = self.data.sensordata.take
        return lambda: take(index)

    # ---------------------------------------------------------- linearisation
    def linearize(self, ctrl: Sequence[float], *, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
        """Discrete-time Jacobians of one control step about the current state.

        Returns ``(A, B)`` in MuJoCo's state coordinates (position tangent, then velocity):
        ``dx_{k+1} = A dx_k + B du_k`` over one control period with ``ctrl`` held. Each
        physics step is linearised by ``mujoco.mjd_transitionFD`` (centred differences) along
        the nominal substep trajectory and the steps are chained, so the result is exact to
        first order wherever the state is, not only at an equilibrium. The simulation state is
        left unchanged.
        """
        u = _checked_vector(ctrl, self.model.nu, "ctrl")
        nx = 2 * self.model.nv + self.model.na
        saved = np.empty(mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(self.model, self.data, saved, mujoco.mjtState.mjSTATE_INTEGRATION)
        A_total, B_total = np.eye(nx), np.zeros((nx, self.model.nu))
        A = np.zeros((nx, nx))
        B = np.zeros((nx, self.model.nu))
        try:
            self.data.ctrl[:] = u
            for _ in range(self.n_substeps):
                mujoco.mjd_transitionFD(self.model, self.data, eps, True, A, B, None, None)
                A_total = A @ A_total
                B_total = A @ B_total + B
                mujoco.mj_step(self.model, self.data)
        finally:
            mujoco.mj_setState(self.model, self.data, saved, mujoco.mjtState.mjSTATE_INTEGRATION)
            mujoco.mj_forward(self.model, self.data)
        return A_total, B_total


# The ufunc np.clip dispatches to, without np.clip's Python-level argument handling (same
# loop, same results; np.clip itself where numpy does not expose it).
try:
    _clip = np._core.umath.clip
except AttributeError:  # pragma: no cover - another numpy layout
    _clip = np.clip


def split_steps(model: mujoco.MjModel) -> bool:
    """Whether a control step of ``model`` may run as ``mj_step2``, ``mj_step`` × (n − 1),
    ``mj_step1`` instead of ``mj_step`` × n and ``mj_forward``.

    Both compute the same stages on the same data in the same order (``mj_step`` is
    ``mj_step1`` then ``mj_step2``; the position and velocity stages do not read ``ctrl``), so
    the trajectory, the sensors and their delay histories are equal bit for bit
    (``tests/test_sim.py``), and the split form skips the forward pass's
    acceleration stage, which the next step recomputes anyway. It needs every sensor to be a
    position or velocity sensor (``mj_step1`` does not evaluate acceleration-stage sensors,
    e.g. accelerometers and force sensors) and an integrator ``mj_step2`` implements (it
    integrates RK4 models by Euler).
    """
    readable = model.nsensor == 0 or int(model.sensor_needstage.max()) < int(mujoco.mjtStage.mjSTAGE_ACC)
    return readable and model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4


def _checked_vector(values: Sequence[float], size: int, name: str) -> np.ndarray:
    """``values`` as a finite float vector of length ``size``, or a ValueError naming the fault."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 0 and size == 1:
        arr = arr.reshape(1)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{name}[{bad[0]}] is {arr[bad[0]]}; every entry must be finite")
    return arr
