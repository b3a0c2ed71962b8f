"""Trajectories and collections of demonstrations, with the validation every loader shares.

A ``Trajectory`` is one demonstration sampled at the control rate. Row ``k`` pairs the
observation ``o_k`` seen at time ``t_k`` with the action ``a_k`` the demonstrator took at
``t_k`` (and, when recorded, the simulator state ``s_k`` and each camera's frame ``I_k`` at
``t_k``). The observation vector is the concatenated sensor readings; camera frames are kept
apart, one ``(T, H, W, C)`` array per camera name in ``images``. ``Demonstrations`` is an
ordered collection of trajectories that share channel names, units, cameras and a nominal
rate, and may carry the Gymnasium spec of the env they were recorded in.

Both are immutable: arrays are stored as read-only float64 (images: uint8) copies, so a
trajectory never aliases its caller's buffers and cannot change after it was validated.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

# How far a trajectory's sample spacing may stray from the declared control period (relative).
# Ours: a simulated or logged control loop keeps its period to well under 1 %, a dropped
# sample doubles an interval.
TIME_STEP_TOLERANCE = 0.1

# The per-time-step array fields of a Trajectory, in storage order.
ARRAY_FIELDS: tuple[str, ...] = ("t", "observations", "actions", "states", "images")
OPTIONAL_FIELDS: tuple[str, ...] = ("states", "images")

# Expected layout of each array field, used in error messages.
_LAYOUT = {
    "t": "(T,)",
    "observations": "(T, do)",
    "actions": "(T, da)",
    "states": "(T, ds)",
    "images": "{camera: (T, H, W, C)}",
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


def _copy_array(value: Any, name: str, layout: str | None = None) -> np.ndarray:
    """A private copy of ``value`` (copying first, so later checks see what is stored)."""
    if value is None:
        raise DemonstrationError(f"{name} is missing; expected an array of shape {layout or _LAYOUT[name]}")
    try:
        return np.array(value, copy=True)
    except (TypeError, ValueError) as exc:  # ragged nested lists, unconvertible objects
        raise DemonstrationError(f"{name} cannot be converted to an array: {exc}") from None


def _check_finite(array: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(np.argwhere(bad)[0])
        raise DemonstrationError(f"{name}[{_index_str(index)}] is {float(array[index])}")


def _float_field(value: Any, name: str, n_rows: int | None, *, may_be_empty: bool = False) -> np.ndarray:
    """A finite float64 copy of ``value`` with the layout ``_LAYOUT[name]`` (``may_be_empty``:
    zero columns allowed)."""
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
    if array.ndim == 2 and array.shape[1] < 1 and not may_be_empty:
        hint = " (only a trajectory with images may have no observation vector)" if name == "observations" else ""
        raise DemonstrationError(f"{name} has shape {array.shape}; expected at least one column{hint}")
    array = array.astype(np.float64, copy=False)
    _check_finite(array, name)
    return array


def check_channel_name(name: Any, where: str) -> str:
    """A camera or sensor group name usable as a key in every format (an .npz entry, an HDF5
    group, a Dict space), where a "/" would nest."""
    if not isinstance(name, str) or not name or "/" in name:
        raise DemonstrationError(f"{where}: channel name {name!r} must be a non-empty string without '/'")
    return name


def _image_field(value: Any, name: str, n_rows: int) -> np.ndarray:
    array = _copy_array(value, name, "(T, H, W, C)")
    if array.dtype != np.uint8:
        raise DemonstrationError(f"{name} has dtype {array.dtype}; expected uint8")
    if array.ndim != 4 or array.shape[0] != n_rows or min(array.shape[1:]) < 1:
        raise DemonstrationError(
            f"{name} has shape {array.shape}; expected (T, H, W, C) with T = {n_rows}"
        )
    return array


def _images_field(value: Any, n_rows: int) -> Mapping[str, np.ndarray] | None:
    """Per-camera frame arrays as a read-only mapping (``None`` for no images)."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise DemonstrationError(
            f"images is a {type(value).__name__}; expected a mapping of camera name -> (T, H, W, C) "
            "uint8 frames, e.g. {'front': frames}"
        )
    if not value:
        return None
    return MappingProxyType({
        check_channel_name(camera, "images"): _image_field(frames, f"images[{camera!r}]", n_rows)
        for camera, frames in value.items()
    })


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
    images = _images_field(images, n)
    clean: dict[str, Any] = {
        "t": t,
        "observations": _float_field(observations, "observations", n, may_be_empty=images is not None),
        "actions": _float_field(actions, "actions", n),
        "states": None if states is None else _float_field(states, "states", n),
        "images": images,
    }
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise DemonstrationError(
            f"t is not strictly increasing at index {k}: "
            f"t[{k}] = {float(t[k])!r} <= t[{k - 1}] = {float(t[k - 1])!r}"
        )
    for key in ARRAY_FIELDS:
        for array in (clean["images"] or {}).values() if key == "images" else [clean[key]]:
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
        observations: (T, do) what the demonstrator's policy sees of its sensors, ``o_k`` at
            ``t_k`` (``do`` may be 0 when the trajectory has images: cameras only).
        actions: (T, da) the action taken at ``t_k``, after seeing ``o_k``.
        states: optional (T, ds) simulator state at ``t_k`` (not seen by the policy).
        images: optional mapping of camera name -> (T, H, W, C) uint8 frames, row ``k`` the
            frame the camera's channel showed at ``t_k``; stored as a read-only mapping.
        info: JSON scalars and strings describing the trajectory (seed, initial state, ...).
        name: a label, unique within a ``Demonstrations`` when not empty.

    Raises:
        DemonstrationError: if any field is malformed (see ``validate``).
    """

    t: np.ndarray
    observations: np.ndarray
    actions: np.ndarray
    states: np.ndarray | None = None
    images: Mapping[str, np.ndarray] | None = None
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
            parts.append(f"images={ {camera: frames.shape[1:] for camera, frames in self.images.items()} }")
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


def _rate(value: Any, name: str) -> float:
    try:
        rate = float(value)
    except (TypeError, ValueError):
        raise DemonstrationError(f"{name} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not (math.isfinite(rate) and rate > 0):
        raise DemonstrationError(f"{name} is {value!r}; expected a finite number > 0")
    return rate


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
        sensor_groups: the observation's sensor channels, group name -> its observation names
            (together ``observation_names``, in order), e.g. ``{"state": ("x", ...)}``; empty:
            undeclared. A ``Dict`` observation space has one entry per group and camera.
        cameras: camera name -> frame rate in Hz; every trajectory carries exactly these
            cameras' frames in ``images`` (held between frames at the control rate). Default:
            the cameras of trajectory 0 at ``rate_hz``.
        env_spec: the Gymnasium ``EnvSpec`` of the env they were recorded in, in its JSON form
            (``json.loads(spec.to_json())``: id, entry point, config overrides as ``kwargs``,
            ``max_episode_steps``), so the env can be made again; empty when unknown. Its
            ``id`` fills an empty ``env_id``.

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
    sensor_groups: dict[str, tuple[str, ...]] = field(default_factory=dict)
    cameras: dict[str, float] = field(default_factory=dict)
    env_spec: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        trajectories = tuple(self.trajectories)
        obs_names = _names(self.observation_names, "observation_names")
        act_names = _names(self.action_names, "action_names")
        state_names = _names(self.state_names, "state_names")
        units = self._check_units(self.units, set(obs_names + act_names + state_names))
        rate_hz = _rate(self.rate_hz, "rate_hz")
        for key in ("env_id", "source"):
            if not isinstance(getattr(self, key), str):
                raise DemonstrationError(f"{key} must be a string, got {getattr(self, key)!r}")
        groups = self._check_groups(self.sensor_groups, obs_names)
        first = trajectories[0] if trajectories and isinstance(trajectories[0], Trajectory) else None
        cameras = self._check_cameras(self.cameras, groups, first, rate_hz)
        env_spec, env_id = self._check_env_spec(self.env_spec, self.env_id)
        for key, value in (("trajectories", trajectories), ("observation_names", obs_names),
                           ("action_names", act_names), ("state_names", state_names),
                           ("units", units), ("rate_hz", rate_hz), ("sensor_groups", groups),
                           ("cameras", cameras), ("env_spec", env_spec), ("env_id", env_id)):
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

    @staticmethod
    def _check_groups(groups: Any, observation_names: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
        if not isinstance(groups, Mapping):
            raise DemonstrationError(f"sensor_groups must be a mapping, got {type(groups).__name__}")
        clean = {}
        for name, members in groups.items():
            check_channel_name(name, "sensor_groups")
            clean[name] = _names(members, f"sensor_groups[{name!r}]")
        covered = tuple(n for members in clean.values() for n in members)
        if clean and covered != observation_names:
            raise DemonstrationError(
                f"sensor_groups cover {list(covered)}; expected observation_names "
                f"{list(observation_names)} in order, each in exactly one group"
            )
        return clean

    @staticmethod
    def _check_cameras(cameras: Any, groups: Mapping[str, Any], first: Trajectory | None,
                       rate_hz: float) -> dict[str, float]:
        if not isinstance(cameras, Mapping):
            raise DemonstrationError(f"cameras must be a mapping of camera name -> rate_hz, got {type(cameras).__name__}")
        if not cameras and first is not None and first.images is not None:
            cameras = {camera: rate_hz for camera in first.images}
        clean = {}
        for camera, rate in cameras.items():
            check_channel_name(camera, "cameras")
            if camera in groups:
                raise DemonstrationError(f"cameras names {camera!r}, which is also a sensor group")
            clean[camera] = _rate(rate, f"cameras[{camera!r}]")
        return clean

    @staticmethod
    def _check_env_spec(spec: Any, env_id: str) -> tuple[dict[str, Any], str]:
        if not isinstance(spec, Mapping):
            raise DemonstrationError(f"env_spec must be a mapping (an EnvSpec's JSON form), got {type(spec).__name__}")
        if not spec:
            return {}, env_id
        try:  # what a JSON header will give back: tuples become lists, keys strings
            clean = json.loads(json.dumps(dict(spec), allow_nan=False))
        except (TypeError, ValueError) as exc:
            raise DemonstrationError(f"env_spec is not JSON ({exc})") from None
        spec_id = clean.get("id")
        if not isinstance(spec_id, str) or not spec_id:
            raise DemonstrationError(f"env_spec['id'] is {spec_id!r}; expected the env id")
        if env_id and env_id != spec_id:
            raise DemonstrationError(f"env_spec['id'] is {spec_id!r} but env_id is {env_id!r}")
        return clean, spec_id

    def _check_time_axis(self, traj: Trajectory, where: str) -> None:
        """Consecutive samples are one control period ``1 / rate_hz`` apart, within
        :data:`TIME_STEP_TOLERANCE`: a gap (dropped or spliced samples) or a wrong rate would
        silently change what every learner reads as one step."""
        if traj.T < 2:
            return
        steps = np.diff(traj.t) * self.rate_hz  # in control periods
        bad = np.flatnonzero(np.abs(steps - 1.0) > TIME_STEP_TOLERANCE)
        if bad.size:
            k = int(bad[0])
            raise DemonstrationError(
                f"{where}: t[{k + 1}] - t[{k}] = {traj.t[k + 1] - traj.t[k]:g} s, but rate_hz={self.rate_hz:g} "
                f"means one step is {1.0 / self.rate_hz:g} s (tolerance {TIME_STEP_TOLERANCE:.0%}); "
                "split the trajectory at the gap or give the rate it was sampled at")

    def _check_trajectories(self) -> None:
        if not self.trajectories:
            raise DemonstrationError("trajectories is empty; expected at least one Trajectory")
        frame_shapes: dict[str, tuple[int, ...]] = {}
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
            # Every trajectory carries the declared cameras, each of one frame shape, so they
            # stack and export alike.
            carried = sorted(traj.images or {})
            if carried != sorted(self.cameras):
                raise DemonstrationError(
                    f"{where}: carries images of cameras {carried} but cameras declares "
                    f"{sorted(self.cameras)}; every trajectory must carry the declared cameras' frames"
                )
            for camera, frames in (traj.images or {}).items():
                shape = frames.shape[1:]
                if frame_shapes.setdefault(camera, shape) != shape:
                    raise DemonstrationError(
                        f"{where}: images[{camera!r}] has frame shape {shape} but earlier "
                        f"trajectories have {frame_shapes[camera]}; all trajectories must carry "
                        "images of one frame shape per camera"
                    )
            if traj.name:
                if traj.name in seen_names:
                    raise DemonstrationError(
                        f"{where}: name repeats trajectory {seen_names[traj.name]}'s"
                    )
                seen_names[traj.name] = i
            self._check_time_axis(traj, where)  # last: a structural fault is the clearer message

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

    def concatenate(self, field_name: str, *, camera: str | None = None) -> np.ndarray:
        """One array field stacked over all trajectories along time (a new, writable array);
        for ``"images"``, one camera's frames (``camera`` may be omitted when there is one)."""
        if field_name not in ARRAY_FIELDS:
            raise ValueError(f"unknown field {field_name!r}; expected one of {ARRAY_FIELDS}")
        if field_name == "images":
            if not self.cameras:
                raise ValueError("these demonstrations carry no images")
            if camera is None and len(self.cameras) == 1:
                (camera,) = self.cameras
            if camera not in self.cameras:
                raise ValueError(f"camera is {camera!r}; these demonstrations carry images of {sorted(self.cameras)}")
            return np.concatenate([traj.images[camera] for traj in self.trajectories], axis=0)
        arrays = [getattr(traj, field_name) for traj in self.trajectories]
        if any(a is None for a in arrays):
            raise ValueError(f"these demonstrations carry no {field_name}")
        return np.concatenate(arrays, axis=0)

    def __repr__(self) -> str:
        cameras = f", cameras={list(self.cameras)}" if self.cameras else ""
        return (f"Demonstrations({len(self)} trajectories, T={[t.T for t in self]}, "
                f"observations={list(self.observation_names)}, actions={list(self.action_names)}{cameras}, "
                f"rate_hz={self.rate_hz:g}, env_id={self.env_id!r}, source={self.source!r})")


# --------------------------------------------------------------------------------------------
# Exact comparison
# --------------------------------------------------------------------------------------------


def _same_array(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    # Bytes, not values: -0.0 vs 0.0 counts as a difference in a round trip.
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _same_images(a: Mapping[str, np.ndarray] | None, b: Mapping[str, np.ndarray] | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return sorted(a) == sorted(b) and all(_same_array(a[camera], b[camera]) for camera in a)


def _typed(info: Mapping[str, Any]) -> dict[str, tuple[type, Any]]:
    # 1 == 1.0 == True in Python; a lossless round trip keeps the type too.
    return {key: (type(value), value) for key, value in info.items()}


def equal(a: Trajectory | Demonstrations, b: Trajectory | Demonstrations) -> bool:
    """True if ``a`` and ``b`` hold bit-identical arrays and identical metadata."""
    if isinstance(a, Trajectory) and isinstance(b, Trajectory):
        return (a.name == b.name and _typed(a.info) == _typed(b.info)
                and _same_images(a.images, b.images)
                and all(_same_array(getattr(a, f), getattr(b, f)) for f in ARRAY_FIELDS if f != "images"))
    if isinstance(a, Demonstrations) and isinstance(b, Demonstrations):
        meta = ("observation_names", "action_names", "state_names", "units", "rate_hz",
                "env_id", "source", "sensor_groups", "cameras", "env_spec")
        return (all(getattr(a, key) == getattr(b, key) for key in meta)
                and list(a.sensor_groups) == list(b.sensor_groups)
                and len(a) == len(b) and all(equal(x, y) for x, y in zip(a, b)))
    raise TypeError(f"cannot compare {type(a).__name__} with {type(b).__name__}")
