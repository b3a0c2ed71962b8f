"""Demonstrations as a single ``.npz`` file, written atomically and read without pickle.

Layout (format version 2)::

    meta                    0-d unicode array: the JSON header (see ``lab.data._meta``): format
                            name and version, channel names, units, rate_hz, env_id, source,
                            sensor groups, cameras, env spec, n_trajectories and, per
                            trajectory, its name, info and stored fields
    traj_{i}/t              (T,) float64
    traj_{i}/observations   (T, do) float64
    traj_{i}/actions        (T, da) float64
    traj_{i}/states         (T, ds) float64, only if trajectory i has states
    traj_{i}/images/{cam}   (T, H, W, C) uint8, one per declared camera, if the demonstrations
                            have cameras

Version 1 files (``traj_{i}/images`` a single array) load with that array as camera
``_meta.V1_CAMERA``.
"""

from __future__ import annotations

import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from lab.atomic_io import atomic_open
from lab.data import _meta
from lab.data.trajectory import DemonstrationError, Demonstrations, Trajectory

META_KEY = "meta"

# What np.load and NpzFile.__getitem__ raise on a truncated, corrupt or foreign file.
_READ_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, ValueError, OSError)


def _array_key(index: int, field_name: str, camera: str | None = None) -> str:
    return f"traj_{index}/{field_name}" if camera is None else f"traj_{index}/{field_name}/{camera}"


def save_npz(demos: Demonstrations, path: str | os.PathLike[str]) -> Path:
    """Write ``demos`` to ``path`` (exactly that name; no suffix is added) and return the path.

    The data is validated first and written to a temporary file in the same directory that
    replaces ``path`` only once complete and synced, so a failure leaves any previous file
    untouched and no partial or temporary file behind.

    Raises:
        DemonstrationError: if ``demos`` fails validation.
        OSError: if the directory is missing or not writable.
    """
    if not isinstance(demos, Demonstrations):
        raise DemonstrationError(f"expected Demonstrations, got {type(demos).__name__}")
    path = Path(path)
    try:
        demos.validate()
    except DemonstrationError as exc:
        raise DemonstrationError(f"{path}: refusing to save: {exc}") from None

    arrays: dict[str, np.ndarray] = {META_KEY: np.array(_meta.dumps(demos))}
    for i, traj in enumerate(demos):
        for field_name in _meta.encode_fields(traj):
            if field_name == "images":
                for camera, frames in traj.images.items():
                    arrays[_array_key(i, field_name, camera)] = frames
            else:
                arrays[_array_key(i, field_name)] = getattr(traj, field_name)

    with atomic_open(path, "wb") as file:
        np.savez_compressed(file, **arrays)
    return path


def load_npz(path: str | os.PathLike[str]) -> Demonstrations:
    """Read and validate demonstrations written by ``save_npz``.

    Raises:
        DemonstrationError: naming ``path`` (and the trajectory index and field, where there is
            one) if the file is missing, not an .npz file, truncated or corrupt, of another
            format version, or holds data that fails validation.
    """
    path = Path(path)
    if not path.is_file():
        raise DemonstrationError(f"{path}: no such file")
    contents = _read_archive(path)
    try:
        return _decode(contents)
    except DemonstrationError as exc:
        raise DemonstrationError(f"{path}: {exc}") from None


def _read_archive(path: Path) -> dict[str, np.ndarray]:
    """Every entry of the archive, read eagerly so corruption shows up here and not later."""
    # We own the file handle: np.load given a path leaks it when the zip is unreadable.
    try:
        file = open(path, "rb")
    except OSError as exc:  # permissions, a path that vanished since the is_file check
        raise _unreadable(path, exc) from None
    with file:
        head = file.read(6)
        file.seek(0)
        if not head.startswith((b"PK\x03\x04", b"PK\x05\x06", b"\x93NUMPY")):
            # np.load would call anything else "pickled data"
            raise DemonstrationError(f"{path}: not a readable .npz file (an .npz file is a zip archive; this one "
                                     f"starts with {head!r})")
        try:
            npz = np.load(file, allow_pickle=False)
        except _READ_ERRORS as exc:
            raise _unreadable(path, exc) from None
        if not isinstance(npz, np.lib.npyio.NpzFile):
            raise DemonstrationError(f"{path}: is a .npy array, not an .npz archive")
        try:
            with npz:
                return {key: npz[key] for key in npz.files}
        except _READ_ERRORS as exc:  # a damaged member: bad CRC, truncated deflate stream, ...
            raise _unreadable(path, exc) from None


def _unreadable(path: Path, exc: BaseException) -> DemonstrationError:
    return DemonstrationError(f"{path}: not a readable .npz file ({type(exc).__name__}: {exc})")


def _decode(contents: dict[str, np.ndarray]) -> Demonstrations:
    meta = contents.pop(META_KEY, None)
    if meta is None:
        raise DemonstrationError(f"no {META_KEY!r} entry; not written by lab.data.save_npz")
    if meta.ndim != 0 or meta.dtype.kind != "U":
        raise DemonstrationError(
            f"{META_KEY!r} has dtype {meta.dtype} and shape {meta.shape}; expected a 0-d string"
        )
    header = _meta.loads(str(meta[()]))

    cameras = list(header.metadata.get("cameras", {}))
    trajectories = []
    for i, entry in enumerate(header.trajectories):
        fields: dict = {}
        for field_name in entry.fields:
            if field_name == "images":
                keys = ({_meta.V1_CAMERA: _array_key(i, field_name)} if header.version == 1
                        else {camera: _array_key(i, field_name, camera) for camera in cameras})
            else:
                keys = {None: _array_key(i, field_name)}
            for camera, key in keys.items():
                if key not in contents:
                    raise DemonstrationError(f"trajectory {i} ({entry.name!r}): missing array {key!r}")
                if camera is None:
                    fields[field_name] = contents.pop(key)
                else:
                    fields.setdefault(field_name, {})[camera] = contents.pop(key)
        try:
            trajectories.append(Trajectory(**fields, info=entry.info, name=entry.name))
        except DemonstrationError as exc:
            raise DemonstrationError(f"trajectory {i} ({entry.name!r}): {exc}") from None
    if contents:
        # Entries the header does not describe: a damaged or hand-edited file.
        raise DemonstrationError(f"unexpected entries {sorted(contents)}")
    return Demonstrations(trajectories=tuple(trajectories), **header.metadata)
