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
# Bump when the layout changes; readers refuse versions they do not know.
FORMAT_VERSION = 1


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
    if version != FORMAT_VERSION:
        raise DemonstrationError(
            f"format version {version!r} is not supported (this lab reads version {FORMAT_VERSION})"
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
    return Header(metadata=metadata, trajectories=tuple(trajectories))


def loads(text: str) -> Header:
    """Parse and check a JSON header string."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DemonstrationError(f"header is not valid JSON: {exc}") from None
    return decode(obj)
