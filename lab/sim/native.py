"""A whole episode's physics in compiled code: MuJoCo's C stepping called from numba.

An env step through the Gymnasium API costs a few tens of µs of Python around MuJoCo's own
work (argument checks, sensor gathers, the info dict, the wrappers), as much as the physics of a
small model. A policy that is itself compiled (the CTD agent's step) can run a whole episode
in one compiled call instead: it calls :func:`plant_step` once per control step through a
function pointer, and never returns to Python in between. ``lab.rollout.rollout`` takes that
path where the env and the policy both offer it, and gives the same trajectory, bit for bit,
as its step-by-step loop (``tests/test_native_rollout.py``).

:func:`plant_step` is what ``MujocoEnv.step`` does to the noise-free physics, described by
numbers instead of Python hooks (:class:`NativePlant` packs them): write the command into
``ctrl``, run the ``n_substeps`` physics steps (the same C calls as
:meth:`Simulation.advance <lab.sim.Simulation.advance>`), check for divergence (a new MuJoCo
warning, a non-finite position or velocity), record the executed command (clamped to the
control range as MuJoCo clamps it), read the observation sensors and the task state, wrapping
the entries that are angles. It also keeps the episode's record: per step the time, the
observation and the state before the step and the executed command. What it cannot do (noise
wrappers, cameras, terminal states, a task's own Python observation or state hooks) keeps an
env on the Python path (``MujocoEnv.native_plant`` decides).

MuJoCo's functions are bound by name (numba ``ExternalFunction``) from the library the
``mujoco`` package loads, so the compiled code is cached on disk like the lab's other kernels.
Other compiled code calls them through this module too (the arm's servo,
``lab.domains.arm_pole.servo``), with :func:`pointer` to reach the structs and buffers.
"""

from __future__ import annotations

import glob
import math
import os
from dataclasses import dataclass

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import carray, cfunc, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from lab.angles import wrap_float
from lab.sim.errors import SimulationError


def _load_mujoco_library() -> None:
    """Make MuJoCo's C symbols visible to numba's linker (the library the bindings use)."""
    folder = os.path.dirname(mujoco.__file__)
    candidates = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")) + glob.glob(os.path.join(folder, "libmujoco*.dylib")))
    if not candidates:
        raise ImportError(f"no libmujoco shared library next to the mujoco package in {folder}")
    llvm.load_library_permanently(candidates[0])


_load_mujoco_library()
_STEP_SIGNATURE = types.void(types.voidptr, types.voidptr)
mj_step = types.ExternalFunction("mj_step", _STEP_SIGNATURE)
mj_forward = types.ExternalFunction("mj_forward", _STEP_SIGNATURE)
mj_step1 = types.ExternalFunction("mj_step1", _STEP_SIGNATURE)
mj_step2 = types.ExternalFunction("mj_step2", _STEP_SIGNATURE)
# What other compiled code calls (the arm's operational-space servo): the position and
# velocity stages of mj_forward, the dense mass matrix, a site's Jacobian and its derivative.
mj_fwdPosition = types.ExternalFunction("mj_fwdPosition", _STEP_SIGNATURE)
mj_fwdVelocity = types.ExternalFunction("mj_fwdVelocity", _STEP_SIGNATURE)
mj_fullM = types.ExternalFunction("mj_fullM", types.void(types.voidptr, types.voidptr, types.voidptr))
mj_jacSite = types.ExternalFunction("mj_jacSite", types.void(types.voidptr, types.voidptr, types.voidptr, types.voidptr,
                                                             types.int32))
# (m, d, jacp, jacr, point[3], body)
mj_jacDot = types.ExternalFunction("mj_jacDot", types.void(types.voidptr, types.voidptr, types.voidptr, types.voidptr,
                                                           types.voidptr, types.int32))

# The C signature of a plant step: (plant, command, executed, observation) -> status. A
# compiled policy declares its argument as this type and calls whatever step it is given.
PLANT_STEP_SIGNATURE = types.int64(types.voidptr, types.voidptr, types.voidptr, types.voidptr)
OK, DIVERGED, BAD_COMMAND, FULL = 0, 1, 2, 3  # plant_step's status

# The plant's int64 descriptor: addresses, sizes and the step counter, then the index lists.
(_MODEL, _DATA, _CTRL, _SENSORS, _QPOS, _QVEL, _WARNINGS, _WARNING_STRIDE, _N_WARNINGS, _N_SUBSTEPS, _SPLIT, _NU,
 _NQ, _NV, _N_OBS, _N_STATE, _STEP, _CAPACITY, _TIMES, _OBSERVATIONS, _ACTIONS, _STATES, _FLOATS) = range(23)
_HEADER = 23
# The plant's float64 parameters: the timestep and the running time, then ctrl's limits.
(_TIMESTEP, _TIME) = range(2)
_FLOAT_HEADER = 2


@intrinsic
def pointer(typingctx, address):
    """The ``void*`` at an integer address (``struct_address`` of an ``MjModel`` or ``MjData``, an
    array's ``ctypes.data``): how compiled code reaches MuJoCo's structs and buffers."""
    sig = types.voidptr(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


def struct_address(struct) -> int:
    """The C address of a MuJoCo ``MjModel`` or ``MjData``, for ``pointer``. MuJoCo's Python
    bindings expose it only as ``_address`` (as their own numba and ctypes examples use it);
    this is the lab's one reader of it."""
    return int(struct._address)


# The lab's one wrap to [-pi, pi) (lab.angles.wrap_float), compiled here.
_wrap = njit(cache=True)(wrap_float)


@cfunc(PLANT_STEP_SIGNATURE, cache=True)
def plant_step(plant, command, executed, observation):
    """One control step of the plant ``plant`` (an int64 descriptor, see :class:`NativePlant`):
    record the step's row, hold ``command`` (nu,) for ``n_substeps`` physics steps, write the
    executed command into ``executed`` (nu,) and the next observation into ``observation``; the
    status is :data:`OK`, :data:`DIVERGED` (the step was taken; the caller names the fault),
    :data:`BAD_COMMAND` (non-finite: nothing was done) or :data:`FULL` (no row left)."""
    head = carray(plant, (_HEADER,), dtype=np.int64)
    nu, nq, nv, n_obs, n_state = head[_NU], head[_NQ], head[_NV], head[_N_OBS], head[_N_STATE]
    lists = carray(plant, (_HEADER + 2 * n_obs + 2 * n_state + head[_N_WARNINGS],), dtype=np.int64)
    obs_index, obs_wrap = lists[_HEADER : _HEADER + n_obs], lists[_HEADER + n_obs : _HEADER + 2 * n_obs]
    start = _HEADER + 2 * n_obs
    state_index, state_wrap = lists[start : start + n_state], lists[start + n_state : start + 2 * n_state]
    warnings_seen = lists[start + 2 * n_state :]
    floats = carray(pointer(head[_FLOATS]), (_FLOAT_HEADER + 2 * nu,), dtype=np.float64)
    u = carray(command, (nu,), dtype=np.float64)
    u_out = carray(executed, (nu,), dtype=np.float64)
    obs = carray(observation, (n_obs,), dtype=np.float64)
    ctrl = carray(pointer(head[_CTRL]), (nu,), dtype=np.float64)
    qpos = carray(pointer(head[_QPOS]), (nq,), dtype=np.float64)
    qvel = carray(pointer(head[_QVEL]), (nv,), dtype=np.float64)
    k = head[_STEP]
    if k >= head[_CAPACITY]:
        return FULL
    for i in range(nu):
        if not math.isfinite(u[i]):
            return BAD_COMMAND
    capacity = head[_CAPACITY]
    times = carray(pointer(head[_TIMES]), (capacity,), dtype=np.float64)
    observations = carray(pointer(head[_OBSERVATIONS]), (capacity, n_obs), dtype=np.float64)
    actions = carray(pointer(head[_ACTIONS]), (capacity, nu), dtype=np.float64)
    states = carray(pointer(head[_STATES]), (capacity, n_state), dtype=np.float64)
    # The row of this step: the time, observation and state it acts from.
    times[k] = floats[_TIME]
    for j in range(n_obs):
        observations[k, j] = obs[j]
    for j in range(n_state):
        i = state_index[j]
        value = qpos[i] if i < nq else qvel[i - nq]
        states[k, j] = _wrap(value) if state_wrap[j] else value
    for i in range(nu):
        ctrl[i] = u[i]
    model, data = pointer(head[_MODEL]), pointer(head[_DATA])
    t = floats[_TIME]
    if head[_SPLIT]:  # as Simulation.advance, see lab.sim.simulation.split_steps
        mj_step2(model, data)
        for _ in range(head[_N_SUBSTEPS] - 1):
            mj_step(model, data)
        mj_step1(model, data)
    else:
        for _ in range(head[_N_SUBSTEPS]):
            mj_step(model, data)
        mj_forward(model, data)
    for _ in range(head[_N_SUBSTEPS]):
        t += floats[_TIMESTEP]  # as mj_step advances d->time
    floats[_TIME] = t
    head[_STEP] = k + 1
    low, high = floats[_FLOAT_HEADER : _FLOAT_HEADER + nu], floats[_FLOAT_HEADER + nu :]
    for i in range(nu):
        u_out[i] = min(max(ctrl[i], low[i]), high[i])
        actions[k, i] = u_out[i]
    sensors = carray(pointer(head[_SENSORS]), (obs_index.max() + 1,), dtype=np.float64)
    for j in range(n_obs):
        value = sensors[obs_index[j]]
        obs[j] = _wrap(value) if obs_wrap[j] else value
    counts = carray(pointer(head[_WARNINGS]), (head[_N_WARNINGS] * head[_WARNING_STRIDE],), dtype=np.int32)
    for i in range(head[_N_WARNINGS]):
        if counts[i * head[_WARNING_STRIDE]] > warnings_seen[i]:  # as check_divergence: a new warning
            return DIVERGED
    for i in range(nq):
        if not math.isfinite(qpos[i]):
            return DIVERGED
    for i in range(nv):
        if not math.isfinite(qvel[i]):
            return DIVERGED
    return OK


@dataclass
class NativePlant:
    """The noise-free physics of an env, packed for :func:`plant_step`, with room for
    ``capacity`` steps of record. ``function`` is the step's C function, ``descriptor`` the
    plant argument to pass it, ``observation`` the current observation (the compiled caller
    passes it as the step's ``observation``; it starts as the env's last one)."""

    simulation: object  # lab.sim.Simulation (its MjData must not move while the plant lives)
    descriptor: np.ndarray
    floats: np.ndarray
    observation: np.ndarray
    times: np.ndarray
    observations: np.ndarray
    actions: np.ndarray
    states: np.ndarray

    function = plant_step

    @classmethod
    def of(cls, simulation, *, observation_index, observation_wrap, state_index, state_wrap, observation,
           capacity: int) -> NativePlant:
        """A plant over ``simulation`` (a :class:`~lab.sim.Simulation`): its observation is the
        ``sensordata`` entries ``observation_index``, its state the ``[qpos, qvel]`` entries
        ``state_index``, each wrapped to [−π, π) where its ``*_wrap`` flag is set."""
        model, data = simulation.model, simulation.data
        obs_index = np.asarray(observation_index, dtype=np.int64)
        st_index = np.asarray(state_index, dtype=np.int64)
        obs_wrap = np.asarray(observation_wrap, dtype=np.int64)
        st_wrap = np.asarray(state_wrap, dtype=np.int64)
        if obs_index.size == 0 or capacity < 1:
            raise ValueError("a native plant needs at least one observation entry and room for one step")
        if obs_wrap.shape != obs_index.shape or st_wrap.shape != st_index.shape:
            raise ValueError(f"one wrap flag per index: observation {obs_wrap.shape} for {obs_index.shape}, "
                             f"state {st_wrap.shape} for {st_index.shape}")
        warnings_number = data.warning.number  # a strided view of mjData.warning[i].number (int32)
        stride = warnings_number.strides[0] // warnings_number.itemsize
        n_obs, n_state, nu = obs_index.size, st_index.size, model.nu
        record = dict(times=np.empty(capacity), observations=np.empty((capacity, n_obs)),
                      actions=np.empty((capacity, nu)), states=np.empty((capacity, n_state)))
        floats = np.concatenate([[model.opt.timestep, data.time], simulation.ctrl_low, simulation.ctrl_high])
        header = np.zeros(_HEADER, dtype=np.int64)
        header[[_MODEL, _DATA]] = struct_address(model), struct_address(data)
        header[[_CTRL, _SENSORS, _QPOS, _QVEL, _WARNINGS]] = [a.ctypes.data for a in (
            data.ctrl, data.sensordata, data.qpos, data.qvel, warnings_number)]
        header[[_WARNING_STRIDE, _N_WARNINGS, _N_SUBSTEPS, _SPLIT, _NU, _NQ, _NV, _N_OBS, _N_STATE, _CAPACITY]] = (
            stride, warnings_number.size, simulation.n_substeps, simulation.split_steps, nu, model.nq, model.nv, n_obs,
            n_state, capacity)
        header[[_TIMES, _OBSERVATIONS, _ACTIONS, _STATES]] = [record[k].ctypes.data for k in record]
        header[_FLOATS] = floats.ctypes.data
        if warnings_number.flags.owndata or warnings_number.dtype != np.int32:
            raise RuntimeError("mujoco's MjData.warning.number is not an int32 view into MjData: the plant cannot "
                               "watch MuJoCo's warnings")
        descriptor = np.concatenate([header, obs_index, obs_wrap, st_index, st_wrap,
                                     np.asarray(simulation.warnings_seen, dtype=np.int64)])
        return cls(simulation, descriptor, floats, np.array(observation, dtype=np.float64), **record)

    @property
    def steps(self) -> int:
        """Steps taken so far (a diverged one included)."""
        return int(self.descriptor[_STEP])

    def completed_steps(self, status: int) -> int:
        """The steps the Python loop would have completed had it stopped with ``status``: a
        step that diverged raised inside ``env.step`` there."""
        return self.steps - (status == DIVERGED)

    @property
    def time(self) -> float:
        """The physics time the plant has counted (``mj_step`` advances ``d->time`` alike)."""
        return float(self.floats[_TIME])

    def check(self, status: int) -> None:
        """Raise what the Python step would have raised for ``status``: the simulation's own
        ``SimulationError`` after a divergence, a ``ValueError`` for a non-finite command; and
        after a clean run check that the time it counted is MuJoCo's (the record's times are
        counted as ``mj_step`` counts them, so a MuJoCo that counted otherwise would show)."""
        if status == OK and self.time != self.simulation.time:
            raise RuntimeError(f"the native plant counted t = {self.time!r} s, MuJoCo {self.simulation.time!r} s")
        if status == DIVERGED:
            self.simulation.check_divergence()
            raise SimulationError("the native step saw a divergence the simulation does not", time=self.simulation.time)
        if status == BAD_COMMAND:
            raise ValueError("the policy commanded a non-finite action; actions must be finite")
        if status == FULL:
            raise ValueError(f"the native plant has room for {self.times.shape[0]} steps, and they are taken")
