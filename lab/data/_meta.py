"""The JSON header that the .npz and Minari formats share: everything but the arrays.

Keeping one encoder and one checked decoder means both formats describe a
``Demonstrations`` the same way and reject a malformed header with the same messages.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from lab.data.trajectory import (
    ARRAY_FIELDS,
    OPTIONAL_FIELDS,
    DemonstrationError,
    Demonstrations,
    Trajectory,
)

FORMAT_NAME = "lab.data.Demonstrations"
# Bump when the layout changes; readers refuse versions they do not know. Version 2 added
# sensor_groups, cameras and env_spec, and stores images per camera; version 1 files (one
# unnamed image array per trajectory) still load, their images under the camera V1_CAMERA.
FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)
V1_CAMERA = "camera"


@dataclass(frozen=True)
class TrajectoryHeader:
    """What the header says about one trajectory."""

    name: str
    info: dict[str, Any]
    fields: tuple[str, ...]  # the array fields stored for it, a subset of ARRAY_FIELDS


@dataclass(frozen=True)
class Header:
    """A decoded header: the ``Demonstrations`` keyword arguments and one entry per trajectory."""

    metadata: dict[str, Any]
    trajectories: tuple[TrajectoryHeader, ...]
    version: int = FORMAT_VERSION


def encode_fields(traj: Trajectory) -> list[str]:
    """The array fields ``traj`` carries (its optional ones only when present)."""
    return [f for f in ARRAY_FIELDS if getattr(traj, f) is not None]


def encode(demos: Demonstrations) -> dict[str, Any]:
    """The header of ``demos`` as a JSON-ready dict."""
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "observation_names": list(demos.observation_names),
        "action_names": list(demos.action_names),
        "state_names": list(demos.state_names),
        "units": dict(demos.units),
        "rate_hz": demos.rate_hz,
        "env_id": demos.env_id,
        "source": demos.source,
        # Pairs, not objects: the order of the groups is the order of the observation columns,
        # and the JSON text is written with sorted keys.
        "sensor_groups": [[name, list(members)] for name, members in demos.sensor_groups.items()],
        "cameras": [[camera, rate] for camera, rate in demos.cameras.items()],
        "env_spec": dict(demos.env_spec),
        "n_trajectories": len(demos),
        "trajectories": [
            {
                "name": traj.name,
                "info": dict(traj.info),
                "fields": encode_fields(traj),
            }
            for traj in demos
        ],
    }


def dumps(demos: Demonstrations) -> str:
    """The header as a JSON string (strict JSON: no NaN, which validation already excludes)."""
    return json.dumps(encode(demos), allow_nan=False, sort_keys=True)


def _get(obj: dict[str, Any], key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if key not in obj:
        raise DemonstrationError(f"{where} has no {key!r}")
    value = obj[key]
    # bool is an int in Python; a header with "rate_hz": true is malformed, not 1 Hz.
    if not isinstance(value, kind) or (isinstance(value, bool) and bool not in _tuple(kind)):
        raise DemonstrationError(f"{where}[{key!r}] is {value!r}; expected {_kind_name(kind)}")
    return value


def _tuple(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def _kind_name(kind: type | tuple[type, ...]) -> str:
    return " or ".join(k.__name__ for k in _tuple(kind))


def decode(obj: Any) -> Header:
    """Check a header (as parsed from JSON) and split it into its parts.

    Raises:
        DemonstrationError: on a wrong format name or version, or a missing/ill-typed key.
    """
    if not isinstance(obj, dict):
        raise DemonstrationError(f"header is a {type(obj).__name__}; expected a JSON object")
    if obj.get("format") != FORMAT_NAME:
        raise DemonstrationError(
            f"header format is {obj.get('format')!r}; expected {FORMAT_NAME!r}"
        )
    version = obj.get("version")
    if version not in READABLE_VERSIONS or isinstance(version, bool):
        raise DemonstrationError(
            f"format version {version!r} is not supported (this lab reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))})"
        )
    metadata = {
        "observation_names": tuple(_get(obj, "observation_names", list, "header")),
        "action_names": tuple(_get(obj, "action_names", list, "header")),
        "state_names": tuple(_get(obj, "state_names", list, "header")),
        "units": _get(obj, "units", dict, "header"),
        "rate_hz": _get(obj, "rate_hz", (int, float), "header"),
        "env_id": _get(obj, "env_id", str, "header"),
        "source": _get(obj, "source", str, "header"),
    }
    if version >= 2:
        metadata["sensor_groups"] = dict(_pairs(obj, "sensor_groups", list))
        metadata["cameras"] = dict(_pairs(obj, "cameras", (int, float)))
        metadata["env_spec"] = _get(obj, "env_spec", dict, "header")
    n = _get(obj, "n_trajectories", int, "header")
    entries = _get(obj, "trajectories", list, "header")
    if len(entries) != n:
        raise DemonstrationError(
            f"header lists {len(entries)} trajectories but n_trajectories is {n}"
        )
    trajectories = []
    for i, entry in enumerate(entries):
        where = f"header trajectory {i}"
        if not isinstance(entry, dict):
            raise DemonstrationError(f"{where} is {entry!r}; expected a JSON object")
        fields = tuple(_get(entry, "fields", list, where))
        required = tuple(f for f in ARRAY_FIELDS if f not in OPTIONAL_FIELDS)
        unknown = [f for f in fields if f not in ARRAY_FIELDS]
        missing = [f for f in required if f not in fields]
        if unknown or missing:
            raise DemonstrationError(
                f"{where} fields {list(fields)}: unknown {unknown}, missing {missing}"
            )
        trajectories.append(TrajectoryHeader(
            name=_get(entry, "name", str, where),
            info=_get(entry, "info", dict, where),
            fields=fields,
        ))
    if version >= 2 and not metadata["cameras"]:
        with_images = [i for i, entry in enumerate(trajectories) if "images" in entry.fields]
        if with_images:
            raise DemonstrationError(
                f"header trajectory {with_images[0]} stores images but the header declares no cameras"
            )
    return Header(metadata=metadata, trajectories=tuple(trajectories), version=version)


def _pairs(obj: dict[str, Any], key: str, kind: type | tuple[type, ...]) -> list[tuple[str, Any]]:
    """A header list of ``[name, value]`` pairs, checked."""
    pairs = []
    for i, pair in enumerate(_get(obj, key, list, "header")):
        ok = isinstance(pair, list) and len(pair) == 2 and isinstance(pair[0], str)
        if not ok or not isinstance(pair[1], kind) or isinstance(pair[1], bool):
            raise DemonstrationError(
                f"header[{key!r}][{i}] is {pair!r}; expected a [name, {_kind_name(kind)}] pair"
            )
        pairs.append((pair[0], pair[1]))
    return pairs


def loads(text: str) -> Header:
    """Parse and check a JSON header string."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DemonstrationError(f"header is not valid JSON: {exc}") from None
    return decode(obj)
