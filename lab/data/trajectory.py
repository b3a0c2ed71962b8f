"""Trajectories and collections of demonstrations, with the validation every loader shares.

A ``Trajectory`` is one demonstration sampled at the control rate. Row ``k`` pairs the
observation ``o_k`` seen at time ``t_k`` with the action ``a_k`` the demonstrator took at
``t_k`` (and, when recorded, the simulator state ``s_k`` and camera frame ``I_k`` at ``t_k``).
``Demonstrations`` is an ordered collection of trajectories that share channel names, units
and a nominal rate.

Both are immutable: arrays are stored as read-only float64 (images: uint8) copies, so a
trajectory never aliases its caller's buffers and cannot change after it was validated.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# The per-time-step array fields of a Trajectory, in storage order.
ARRAY_FIELDS: tuple[str, ...] = ("t", "observations", "actions", "states", "images")
OPTIONAL_FIELDS: tuple[str, ...] = ("states", "images")

# Expected layout of each array field, used in error messages.
_LAYOUT = {
    "t": "(T,)",
    "observations": "(T, do)",
    "actions": "(T, da)",
    "states": "(T, ds)",
    "images": "(T, H, W, C)",
}


class DemonstrationError(ValueError):
    """Demonstration data, or a file holding it, is malformed.

    The message names what is wrong and where: the file (when there is one), the trajectory
    index, the field, the offending index and the expected shape.
    """


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _index_str(index: tuple[int, ...]) -> str:
    return ", ".join(str(int(i)) for i in index)


def _copy_array(value: Any, name: str) -> np.ndarray:
    """A private copy of ``value`` (copying first, so later checks see what is stored)."""
    if value is None:
        raise DemonstrationError(f"{name} is missing; expected an array of shape {_LAYOUT[name]}")
    try:
        return np.array(value, copy=True)
    except (TypeError, ValueError) as exc:  # ragged nested lists, unconvertible objects
        raise DemonstrationError(f"{name} cannot be converted to an array: {exc}") from None


def _check_finite(array: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(np.argwhere(bad)[0])
        raise DemonstrationError(f"{name}[{_index_str(index)}] is {float(array[index])}")


def _float_field(value: Any, name: str, n_rows: int | None) -> np.ndarray:
    """A finite float64 copy of ``value`` with the layout ``_LAYOUT[name]``."""
    array = _copy_array(value, name)
    # Bools and complex numbers convert to float64 silently and wrongly; refuse them.
    if array.dtype.kind not in "iuf":
        raise DemonstrationError(
            f"{name} has dtype {array.dtype}; expected real numbers (stored as float64)"
        )
    ndim = 1 if name == "t" else 2
    if array.ndim != ndim:
        hint = " (use .reshape(-1, 1) for a single channel)" if array.ndim == 1 else ""
        raise DemonstrationError(
            f"{name} has shape {array.shape}; expected a {ndim}-D array of shape "
            f"{_LAYOUT[name]}{hint}"
        )
    if n_rows is not None and array.shape[0] != n_rows:
        raise DemonstrationError(
            f"{name} has shape {array.shape}; expected {n_rows} rows, one per entry of t "
            f"(shape {_LAYOUT[name]} with T = {n_rows})"
        )
    if array.ndim == 2 and array.shape[1] < 1:
        raise DemonstrationError(f"{name} has shape {array.shape}; expected at least one column")
    array = array.astype(np.float64, copy=False)
    _check_finite(array, name)
    return array


def _image_field(value: Any, n_rows: int) -> np.ndarray:
    array = _copy_array(value, "images")
    if array.dtype != np.uint8:
        raise DemonstrationError(f"images has dtype {array.dtype}; expected uint8")
    if array.ndim != 4 or array.shape[0] != n_rows or min(array.shape[1:]) < 1:
        raise DemonstrationError(
            f"images has shape {array.shape}; expected (T, H, W, C) with T = {n_rows}"
        )
    return array


def _clean_info(info: Any) -> dict[str, Any]:
    """A copy of ``info`` holding only JSON scalars, so every format can store it exactly."""
    if info is None:
        return {}
    if not isinstance(info, Mapping):
        raise DemonstrationError(f"info must be a mapping, got {type(info).__name__}")
    clean: dict[str, Any] = {}
    for key, value in info.items():
        if not isinstance(key, str):
            raise DemonstrationError(f"info key {key!r} is not a string")
        if isinstance(value, np.generic):  # numpy scalars -> the Python scalar JSON knows
            value = value.item()
        if value is not None and not isinstance(value, (bool, int, float, str)):
            raise DemonstrationError(
                f"info[{key!r}] has type {type(value).__name__}; expected a string, number, "
                "bool or None"
            )
        if isinstance(value, float) and not math.isfinite(value):
            raise DemonstrationError(f"info[{key!r}] is {value}; expected a finite number")
        clean[key] = value
    return clean


def validate(
    t: Any,
    observations: Any,
    actions: Any,
    states: Any = None,
    images: Any = None,
    info: Any = None,
    name: Any = "",
) -> dict[str, Any]:
    """Check one trajectory's fields; return clean, read-only copies keyed by field name.

    Raises:
        DemonstrationError: naming the field, the offending index and the expected shape.
    """
    if not isinstance(name, str):
        raise DemonstrationError(f"name must be a string, got {type(name).__name__}")
    t = _float_field(t, "t", None)
    if t.shape[0] < 1:
        raise DemonstrationError("t is empty; a trajectory needs at least one time step")
    n = t.shape[0]
    clean: dict[str, Any] = {
        "t": t,
        "observations": _float_field(observations, "observations", n),
        "actions": _float_field(actions, "actions", n),
        "states": None if states is None else _float_field(states, "states", n),
        "images": None if images is None else _image_field(images, n),
    }
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise DemonstrationError(
            f"t is not strictly increasing at index {k}: "
            f"t[{k}] = {float(t[k])!r} <= t[{k - 1}] = {float(t[k - 1])!r}"
        )
    for array in clean.values():
        if array is not None:
            array.flags.writeable = False
    clean["info"] = _clean_info(info)
    clean["name"] = name
    return clean


# --------------------------------------------------------------------------------------------
# Trajectory
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One demonstration: row ``k`` is what was seen and done at time ``t[k]``.

    Args:
        t: (T,) sample times in seconds, strictly increasing.
        observations: (T, do) what the demonstrator's policy sees, ``o_k`` at ``t_k``.
        actions: (T, da) the action taken at ``t_k``, after seeing ``o_k``.
        states: optional (T, ds) simulator state at ``t_k`` (not seen by the policy).
        images: optional (T, H, W, C) uint8 camera frames at ``t_k``.
        info: JSON scalars and strings describing the trajectory (seed, initial state, ...).
        name: a label, unique within a ``Demonstrations`` when not empty.

    Raises:
        DemonstrationError: if any field is malformed (see ``validate``).
    """

    t: np.ndarray
    observations: np.ndarray
    actions: np.ndarray
    states: np.ndarray | None = None
    images: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)
    name: str = ""

    def __post_init__(self) -> None:
        for key, value in validate(**self._fields()).items():
            # Frozen dataclass: the only way to store the validated copies.
            object.__setattr__(self, key, value)

    def _fields(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def validate(self) -> None:
        """Re-check the stored fields (they change only if someone forced the arrays writable)."""
        validate(**self._fields())

    @property
    def T(self) -> int:  # noqa: N802 - the papers' name for the trajectory length
        """Number of time steps."""
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """Median time step in seconds (robust to the odd jittered sample)."""
        if self.T < 2:
            raise DemonstrationError(
                f"trajectory {self.name!r} has a single sample; dt is undefined"
            )
        return float(np.median(np.diff(self.t)))

    def __repr__(self) -> str:
        parts = [f"name={self.name!r}", f"T={self.T}", f"observations={self.observations.shape[1]}",
                 f"actions={self.actions.shape[1]}"]
        if self.states is not None:
            parts.append(f"states={self.states.shape[1]}")
        if self.images is not None:
            parts.append(f"images={self.images.shape[1:]}")
        return f"Trajectory({', '.join(parts)})"


# --------------------------------------------------------------------------------------------
# Demonstrations
# --------------------------------------------------------------------------------------------


def _names(value: Any, field_name: str) -> tuple[str, ...]:
    if isinstance(value, str):  # a bare string would silently become one name per character
        raise DemonstrationError(f"{field_name} must be a sequence of strings, not a string")
    try:
        names = tuple(value)
    except TypeError:
        raise DemonstrationError(f"{field_name} must be a sequence of strings") from None
    for i, name in enumerate(names):
        if not isinstance(name, str) or not name:
            raise DemonstrationError(f"{field_name}[{i}] is {name!r}; expected a non-empty string")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise DemonstrationError(f"{field_name} repeats {duplicates}")
    return names


@dataclass(frozen=True, eq=False, kw_only=True)
class Demonstrations:
    """An ordered collection of trajectories sharing channel names, units and a rate.

    Args:
        trajectories: the demonstrations, in order.
        observation_names: one name per observation column.
        action_names: one name per action column.
        state_names: one name per state column; empty when trajectories carry no states.
        units: channel name -> unit, e.g. ``{"x": "m", "F": "N"}`` (need not cover every channel).
        rate_hz: nominal control rate in Hz.
        env_id: the environment the demonstrations come from, e.g. ``"lab/CartPole-v0"``.
        source: who demonstrated, e.g. ``"expert:lqr"``.

    Raises:
        DemonstrationError: naming the trajectory index, the field and the expected shape.
    """

    trajectories: tuple[Trajectory, ...]
    observation_names: tuple[str, ...]
    action_names: tuple[str, ...]
    state_names: tuple[str, ...] = ()
    units: dict[str, str] = field(default_factory=dict)
    rate_hz: float
    env_id: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        trajectories = tuple(self.trajectories)
        obs_names = _names(self.observation_names, "observation_names")
        act_names = _names(self.action_names, "action_names")
        state_names = _names(self.state_names, "state_names")
        units = self._check_units(self.units, set(obs_names + act_names + state_names))
        try:
            rate_hz = float(self.rate_hz)
        except (TypeError, ValueError):
            raise DemonstrationError(f"rate_hz must be a number, got {self.rate_hz!r}") from None
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise DemonstrationError(f"rate_hz is {rate_hz}; expected a finite number > 0")
        for key in ("env_id", "source"):
            if not isinstance(getattr(self, key), str):
                raise DemonstrationError(f"{key} must be a string, got {getattr(self, key)!r}")
        for key, value in (("trajectories", trajectories), ("observation_names", obs_names),
                           ("action_names", act_names), ("state_names", state_names),
                           ("units", units), ("rate_hz", rate_hz)):
            object.__setattr__(self, key, value)
        self._check_trajectories()

    @staticmethod
    def _check_units(units: Any, channels: set[str]) -> dict[str, str]:
        if not isinstance(units, Mapping):
            raise DemonstrationError(f"units must be a mapping, got {type(units).__name__}")
        for key, unit in units.items():
            if key not in channels:
                raise DemonstrationError(
                    f"units names {key!r}, which is not an observation, action or state name"
                )
            if not isinstance(unit, str):
                raise DemonstrationError(f"units[{key!r}] is {unit!r}; expected a string")
        return dict(units)

    def _check_trajectories(self) -> None:
        if not self.trajectories:
            raise DemonstrationError("trajectories is empty; expected at least one Trajectory")
        frame_shape = None
        seen_names: dict[str, int] = {}
        for i, traj in enumerate(self.trajectories):
            if not isinstance(traj, Trajectory):
                raise DemonstrationError(
                    f"trajectory {i} is a {type(traj).__name__}, not a Trajectory"
                )
            where = f"trajectory {i} ({traj.name!r})"
            expected = {"observations": len(self.observation_names),
                        "actions": len(self.action_names), "states": len(self.state_names)}
            for key, width in expected.items():
                array = getattr(traj, key)
                if key == "states" and width == 0:
                    if array is not None:
                        raise DemonstrationError(
                            f"{where}: has states of shape {array.shape} but state_names is empty"
                        )
                    continue
                if array is None:
                    raise DemonstrationError(
                        f"{where}: states is missing; expected shape ({traj.T}, {width}) "
                        f"for {width} state_names"
                    )
                if array.shape[1] != width:
                    raise DemonstrationError(
                        f"{where}: {key} has shape {array.shape}; expected ({traj.T}, {width}), "
                        f"one column per name in {key[:-1]}_names"
                    )
            # All or none carry images, of one frame size, so they stack and export alike.
            shape = None if traj.images is None else traj.images.shape[1:]
            if i == 0:
                frame_shape = shape
            elif shape != frame_shape:
                def describe(s: tuple[int, ...] | None) -> str:
                    return "no images" if s is None else f"images of frame shape {s}"

                raise DemonstrationError(
                    f"{where}: has {describe(shape)} but trajectory 0 has {describe(frame_shape)}; "
                    "all trajectories must carry images of one frame shape, or none"
                )
            if traj.name:
                if traj.name in seen_names:
                    raise DemonstrationError(
                        f"{where}: name repeats trajectory {seen_names[traj.name]}'s"
                    )
                seen_names[traj.name] = i

    def validate(self) -> None:
        """Re-check every trajectory and the collection (e.g. before writing it to disk)."""
        for i, traj in enumerate(self.trajectories):
            try:
                traj.validate()
            except DemonstrationError as exc:
                raise DemonstrationError(f"trajectory {i} ({traj.name!r}): {exc}") from None
        self._check_trajectories()

    @property
    def dt(self) -> float:
        """Nominal control period in seconds."""
        return 1.0 / self.rate_hz

    @property
    def names(self) -> tuple[str, ...]:
        """The trajectories' names, in order."""
        return tuple(traj.name for traj in self.trajectories)

    def __len__(self) -> int:
        return len(self.trajectories)

    def __iter__(self) -> Iterator[Trajectory]:
        return iter(self.trajectories)

    def __getitem__(self, key: int | str) -> Trajectory:
        """The trajectory at an index, or the one with a given name."""
        if isinstance(key, str):
            for traj in self.trajectories:
                if traj.name == key:
                    return traj
            raise KeyError(f"no trajectory named {key!r}; names are {list(self.names)}")
        return self.trajectories[key]

    def concatenate(self, field_name: str) -> np.ndarray:
        """One array field stacked over all trajectories along time (a new, writable array)."""
        if field_name not in ARRAY_FIELDS:
            raise ValueError(f"unknown field {field_name!r}; expected one of {ARRAY_FIELDS}")
        arrays = [getattr(traj, field_name) for traj in self.trajectories]
        if any(a is None for a in arrays):
            raise ValueError(f"these demonstrations carry no {field_name}")
        return np.concatenate(arrays, axis=0)

    def __repr__(self) -> str:
        return (f"Demonstrations({len(self)} trajectories, T={[t.T for t in self]}, "
                f"observations={list(self.observation_names)}, actions={list(self.action_names)}, "
                f"rate_hz={self.rate_hz:g}, env_id={self.env_id!r}, source={self.source!r})")


# --------------------------------------------------------------------------------------------
# Exact comparison
# --------------------------------------------------------------------------------------------


def _same_array(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    # Bytes, not values: -0.0 vs 0.0 counts as a difference in a round trip.
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _typed(info: Mapping[str, Any]) -> dict[str, tuple[type, Any]]:
    # 1 == 1.0 == True in Python; a lossless round trip keeps the type too.
    return {key: (type(value), value) for key, value in info.items()}


def equal(a: Trajectory | Demonstrations, b: Trajectory | Demonstrations) -> bool:
    """True if ``a`` and ``b`` hold bit-identical arrays and identical metadata."""
    if isinstance(a, Trajectory) and isinstance(b, Trajectory):
        return (a.name == b.name and _typed(a.info) == _typed(b.info)
                and all(_same_array(getattr(a, f), getattr(b, f)) for f in ARRAY_FIELDS))
    if isinstance(a, Demonstrations) and isinstance(b, Demonstrations):
        meta = ("observation_names", "action_names", "state_names", "units", "rate_hz",
                "env_id", "source")
        return (all(getattr(a, key) == getattr(b, key) for key in meta)
                and len(a) == len(b) and all(equal(x, y) for x, y in zip(a, b)))
    raise TypeError(f"cannot compare {type(a).__name__} with {type(b).__name__}")
