"""Export demonstrations to, and import them from, a local Minari dataset (HDF5 storage).

Mapping. A Minari episode has one more observation than actions: step ``k`` goes from
observation ``k`` with action ``k`` to observation ``k + 1``. A trajectory of ``T`` rows
has no observation after its last action, so it becomes an episode of ``T - 1`` steps:

- ``observations`` = all ``T`` observations ``o_0 .. o_{T-1}``, shaped as the env observes:
  the (T, do) vectors when there are no cameras; with cameras a dict, as the env's ``Dict``
  space, of each sensor group's columns (one group ``"observations"`` when none is declared)
  and each camera's (T, H, W, C) frames, stored raw (no JPEG), so frames stay lossless;
- ``actions`` = ``a_0 .. a_{T-2}``: every step is a real transition, none is padded;
- ``rewards`` = 0 (demonstrations carry none), ``terminations`` = False, ``truncations``
  True on the last step only (the recording stopped; the task did not end);
- ``infos`` has one row per observation, as Minari's own (reset info, then one per step):
  ``t`` (T,), ``action`` (T, da) with the last action ``a_{T-1}`` that no step can hold,
  and ``states`` when present.

The env. The demonstrations' ``env_spec`` becomes the dataset's Gymnasium env spec, so
``minari.load_dataset(id).recover_environment()`` makes the env again with the config it was
recorded under. The dataset's spaces are, unless given, those of that env (so a bounded
actuator gives a bounded action ``Box``); without a spec, unbounded float64 ``Box``es (and
uint8 ``Box``es for frames) of the data's shapes.

Everything else (names, units, rate, env_id, source, groups, cameras, each trajectory's name,
info and fields) is the same JSON header the .npz format uses, under the dataset metadata key
``"lab_demonstrations"``. Arrays are stored as float64 (images uint8), gzip-compressed unless
``compress=False``, and come back bit-identical. Trajectories need ``T >= 2`` to have a step.

Where datasets live. ``data_path`` is the root folder of local datasets, the one Minari reads
from ``MINARI_DATASETS_PATH`` (default ``~/.minari/datasets``); dataset ``"ns/name-v0"`` lives
in ``<root>/ns/name-v0/data``, so ``minari.load_dataset`` finds it when the variable names that
root. The dataset is built in a hidden sibling folder and renamed into place, so a failed
export leaves nothing behind.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lab.data import _meta
from lab.data.trajectory import DemonstrationError, Demonstrations, Trajectory

if TYPE_CHECKING:  # minari pulls in gymnasium and a storage back end: import it only when used
    import gymnasium as gym
    from minari import MinariDataset

METADATA_KEY = "lab_demonstrations"
DATA_FORMAT = "hdf5"
HDF5_FILE = "main_data.hdf5"  # Minari's name for the HDF5 storage's data file
GZIP_LEVEL = 6  # zlib's default: within a few % of level 9's size at a fraction of its time
# The Dict observation's entry for the observation vector when no sensor groups are declared.
DEFAULT_GROUP = "observations"


def _datasets_root(data_path: str | os.PathLike[str] | None) -> Path:
    if data_path is not None:
        # Absolute: Minari's HDF5 storage joins a relative root onto itself a second time.
        return Path(data_path).resolve()
    from minari.storage.datasets_root_dir import get_dataset_path

    return get_dataset_path()  # honours MINARI_DATASETS_PATH, as minari.load_dataset does


def _check_dataset_id(dataset_id: str) -> None:
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        parse_dataset_id(dataset_id)
    except (TypeError, ValueError):  # minari raises TypeError when the -v<N> suffix is absent
        raise DemonstrationError(
            f"dataset id {dataset_id!r} is not of the form '[namespace/]name-v<version>'"
        ) from None


def _group_columns(sensor_groups: dict[str, tuple[str, ...]], width: int) -> list[tuple[str, slice]]:
    """Each sensor group's columns of the observation vector, in order."""
    if not sensor_groups:
        return [(DEFAULT_GROUP, slice(0, width))] if width else []
    columns, start = [], 0
    for name, members in sensor_groups.items():
        columns.append((name, slice(start, start + len(members))))
        start += len(members)
    return columns


def _data_spaces(demos: Demonstrations) -> tuple[gym.spaces.Space, gym.spaces.Box]:
    """Spaces of the data's shapes, knowing no bounds: what an env spec cannot tell us."""
    import gymnasium as gym

    def box(width: int) -> gym.spaces.Box:
        return gym.spaces.Box(low=-np.inf, high=np.inf, shape=(width,), dtype=np.float64)

    action_space = box(len(demos.action_names))
    width = len(demos.observation_names)
    if not demos.cameras:
        return box(width), action_space
    first = demos[0]
    return gym.spaces.Dict({
        **{name: box(cols.stop - cols.start) for name, cols in _group_columns(demos.sensor_groups, width)},
        **{camera: gym.spaces.Box(0, 255, shape=first.images[camera].shape[1:], dtype=np.uint8)
           for camera in demos.cameras},
    }), action_space


def _env_spec(demos: Demonstrations) -> Any:
    """The demonstrations' env spec as a Gymnasium ``EnvSpec`` (``None`` when unknown)."""
    if not demos.env_spec:
        return None
    from gymnasium.envs.registration import EnvSpec

    spec = {"additional_wrappers": [], **demos.env_spec}
    try:
        return EnvSpec.from_json(json.dumps(spec))
    except (TypeError, ValueError) as exc:
        raise DemonstrationError(f"env_spec is not a Gymnasium EnvSpec ({exc})") from None


def _env_spaces(spec: Any) -> tuple[gym.spaces.Space, gym.spaces.Space]:
    """The spaces of the env ``spec`` makes (made, read and closed; a lab env renders nothing
    until it is reset)."""
    import gymnasium as gym

    try:
        env = gym.make(spec, disable_env_checker=True)
    except Exception as exc:  # any failure of a foreign constructor: say what to do instead
        raise DemonstrationError(
            f"cannot make env {spec.id!r} from the demonstrations' env_spec to read its spaces "
            f"({type(exc).__name__}: {exc}); pass observation_space= and action_space="
        ) from None
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def _check_space(space: Any, expected: Any, name: str) -> None:
    """``space`` must hold what ``expected`` (the data's own space) describes."""
    import gymnasium as gym

    if isinstance(expected, gym.spaces.Dict):
        if not isinstance(space, gym.spaces.Dict) or sorted(space.spaces) != sorted(expected.spaces):
            raise DemonstrationError(
                f"{name} must be a Dict with keys {sorted(expected.spaces)} (sensor groups and cameras) "
                f"to hold these demonstrations, got {space}"
            )
        for key, sub in expected.spaces.items():
            _check_space(space.spaces[key], sub, f"{name}[{key!r}]")
        return
    images = expected.dtype == np.uint8
    if (not isinstance(space, gym.spaces.Box) or space.shape != expected.shape
            or (images and space.dtype != np.uint8)):
        kind = "a uint8 Box" if images else "a Box"
        raise DemonstrationError(
            f"{name} must be {kind} of shape {expected.shape} to hold these demonstrations, got {space}"
        )


def _in_dtype(array: np.ndarray, space: Any) -> np.ndarray:
    """``array`` in the float dtype of a Box ``space`` (a plain env's float32) when that loses
    nothing, so the stored data lies in the dataset's space; else as it is (float64)."""
    dtype = getattr(space, "dtype", None)
    if dtype is None or dtype == array.dtype or np.dtype(dtype).kind != "f":
        return array
    narrow = array.astype(dtype)
    return narrow if narrow.astype(array.dtype).tobytes() == array.tobytes() else array


def _episode(traj: Trajectory, demos: Demonstrations, observation_space: Any, action_space: Any) -> Any:
    from minari.data_collector.episode_buffer import EpisodeBuffer

    steps = traj.T - 1
    truncations = np.zeros(steps, dtype=bool)
    truncations[-1] = True
    infos = {"t": traj.t, "action": traj.actions}
    if traj.states is not None:
        infos["states"] = traj.states
    observations: Any = _in_dtype(traj.observations, observation_space)
    if demos.cameras:
        columns = _group_columns(demos.sensor_groups, traj.observations.shape[1])
        observations = {**{name: _in_dtype(traj.observations[:, cols], observation_space[name])
                           for name, cols in columns},
                        **{camera: traj.images[camera] for camera in demos.cameras}}
    return EpisodeBuffer(
        observations=observations,
        actions=_in_dtype(traj.actions[:-1], action_space),
        rewards=np.zeros(steps, dtype=np.float64),
        terminations=np.zeros(steps, dtype=bool),
        truncations=truncations,
        infos=infos,
    )


def to_minari(
    demos: Demonstrations,
    dataset_id: str,
    *,
    data_path: str | os.PathLike[str] | None = None,
    observation_space: gym.spaces.Space | None = None,
    action_space: gym.spaces.Box | None = None,
    overwrite: bool = False,
    compress: bool = True,
) -> MinariDataset:
    """Write ``demos`` as a local Minari dataset and return it opened.

    Args:
        demos: the demonstrations; every trajectory needs at least two samples.
        dataset_id: Minari id, ``"[namespace/]name-v<version>"``.
        data_path: root folder of local datasets; default Minari's (``MINARI_DATASETS_PATH``).
        observation_space: default the env's (made from ``demos.env_spec``); without a spec an
            unbounded float64 Box of shape (do,), or with cameras a Dict of such Boxes per
            sensor group and uint8 Boxes per camera.
        action_space: default the env's; without a spec an unbounded float64 Box (da,).
        overwrite: replace an existing dataset with this id instead of refusing.
        compress: gzip every array of the HDF5 file (lossless; the moth's frames shrink
            about 3.6x); False keeps Minari's own uncompressed layout.

    Raises:
        DemonstrationError: if ``demos`` fails validation, a trajectory is too short, a space
            does not fit, the env of the spec cannot be made (when a space is not given), or
            the dataset exists and ``overwrite`` is False.
        ImportError: if Minari's HDF5 back end (h5py) is not installed.
    """
    import minari
    from minari.dataset._storages import get_minari_storage

    _check_writable(demos, dataset_id)
    env_spec = _env_spec(demos)
    observation_space, action_space = _resolve_spaces(demos, env_spec, observation_space, action_space)
    # Fail on a missing back end before anything is created on disk.
    get_minari_storage(DATA_FORMAT)
    final = _dataset_folder(_datasets_root(data_path) / dataset_id, dataset_id, overwrite)

    # A hidden sibling, skipped by minari.list_local_datasets, renamed into place when complete.
    staging = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.", suffix=".tmp"))
    try:
        _write_storage(staging / "data", demos, dataset_id, env_spec, observation_space, action_space, compress)
        _replace_dir(staging, final)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _mark_namespaces(_datasets_root(data_path), dataset_id)
    return minari.MinariDataset(final / "data")


def _check_writable(demos: Demonstrations, dataset_id: str) -> None:
    """``demos`` can be a Minari dataset named ``dataset_id``: valid, every episode a step long."""
    if not isinstance(demos, Demonstrations):
        raise DemonstrationError(f"expected Demonstrations, got {type(demos).__name__}")
    demos.validate()
    _check_dataset_id(dataset_id)
    for i, traj in enumerate(demos):
        if traj.T < 2:
            raise DemonstrationError(
                f"trajectory {i} ({traj.name!r}) has T = 1; a Minari episode needs at least one "
                "step (two samples)"
            )
    if demos.cameras and not demos.sensor_groups and demos.observation_names and DEFAULT_GROUP in demos.cameras:
        raise DemonstrationError(
            f"camera {DEFAULT_GROUP!r} would collide with the observation vector's Dict entry; declare "
            "sensor_groups or rename the camera"
        )


def _resolve_spaces(demos: Demonstrations, env_spec, observation_space, action_space):
    """The dataset's spaces: those given, else the env's (from its spec), else the data's; each
    checked to hold the data."""
    data_observations, data_actions = _data_spaces(demos)
    if env_spec is not None and (observation_space is None or action_space is None):
        env_observations, env_actions = _env_spaces(env_spec)
        observation_space = env_observations if observation_space is None else observation_space
        action_space = env_actions if action_space is None else action_space
    observation_space = data_observations if observation_space is None else observation_space
    action_space = data_actions if action_space is None else action_space
    _check_space(observation_space, data_observations, "observation_space")
    _check_space(action_space, data_actions, "action_space")
    return observation_space, action_space


def _dataset_folder(final: Path, dataset_id: str, overwrite: bool) -> Path:
    """``final``, its parent made, after refusing an existing dataset (unless ``overwrite``) or
    an existing folder that is not a dataset."""
    if final.exists():
        if not overwrite:
            raise DemonstrationError(
                f"Minari dataset {dataset_id!r} already exists at {final}; "
                "pass overwrite=True to replace it"
            )
        if not (final / "data" / "metadata.json").is_file():
            raise DemonstrationError(
                f"{final} exists but is not a Minari dataset; refusing to delete it"
            )
    final.parent.mkdir(parents=True, exist_ok=True)
    return final


def _write_storage(folder: Path, demos: Demonstrations, dataset_id: str, env_spec, observation_space,
                   action_space, compress: bool) -> None:
    """The dataset's storage in ``folder``: its metadata and one episode per trajectory."""
    import minari
    from minari.dataset.minari_storage import MinariStorage

    storage = MinariStorage.new(
        folder,
        observation_space=observation_space,
        action_space=action_space,
        env_spec=env_spec,
        data_format=DATA_FORMAT,
        jpeg_encoding=False,  # lossless, whatever the spaces look like
    )
    description = f"{len(demos)} demonstrations"
    if demos.env_id:
        description += f" of {demos.env_id}"
    if demos.source:
        description += f" by {demos.source}"
    metadata: dict[str, Any] = {
        "dataset_id": dataset_id,
        "minari_version": minari.__version__,
        "description": description + ", written by lab.data.to_minari",
        METADATA_KEY: _meta.encode(demos),
    }
    if demos.source:
        metadata["algorithm_name"] = demos.source
    storage.update_metadata(metadata)
    storage.update_episodes([_episode(traj, demos, observation_space, action_space) for traj in demos])
    if compress:
        _compress(folder / HDF5_FILE)
        storage.update_metadata({"dataset_size": storage.get_size()})


def _compress(path: Path) -> None:
    """Rewrite the HDF5 file at ``path`` with every array dataset gzip-compressed (level
    ``GZIP_LEVEL``, byte shuffle first): lossless, and read by any h5py, so by Minari, as it
    is. Minari writes its arrays uncompressed and takes no filter option."""
    import h5py

    def copy(source: h5py.Group, target: h5py.Group) -> None:
        target.attrs.update(source.attrs)
        for name, item in source.items():
            if isinstance(item, h5py.Group):
                copy(item, target.create_group(name, track_order=True))
            elif item.shape:  # an array: chunked, so it can be filtered
                data = target.create_dataset(name, data=item[()], dtype=item.dtype, maxshape=item.maxshape,
                                             chunks=True, compression="gzip", compression_opts=GZIP_LEVEL,
                                             shuffle=True)
                data.attrs.update(item.attrs)
            else:  # a scalar cannot be chunked
                target.create_dataset(name, data=item[()], dtype=item.dtype).attrs.update(item.attrs)

    packed = path.with_name(path.name + ".gz.tmp")
    with h5py.File(path, "r") as source, h5py.File(packed, "w", track_order=True) as target:
        copy(source, target)
    os.replace(packed, path)


def _replace_dir(new: Path, final: Path) -> None:
    """Move ``new`` to ``final``, replacing an existing ``final`` only once ``new`` is in place."""
    if not final.exists():
        os.rename(new, final)
        return
    old = new.with_name(new.name + ".old")
    os.rename(final, old)
    try:
        os.rename(new, final)
    except BaseException:
        os.rename(old, final)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _mark_namespaces(root: Path, dataset_id: str) -> None:
    # minari.create_namespace writes these; without them minari.list_local_namespaces misses ours.
    from minari.namespace import NAMESPACE_METADATA_FILENAME

    parts = dataset_id.split("/")[:-1]
    for depth in range(1, len(parts) + 1):
        marker = root.joinpath(*parts[:depth], NAMESPACE_METADATA_FILENAME)
        if not marker.exists():
            marker.write_text(json.dumps({}))


def _open(dataset: str | MinariDataset, data_path: str | os.PathLike[str] | None) -> MinariDataset:
    import minari

    if isinstance(dataset, minari.MinariDataset):
        return dataset
    if not isinstance(dataset, str):
        raise TypeError(f"expected a dataset id or a MinariDataset, got {type(dataset).__name__}")
    location = _datasets_root(data_path) / dataset / "data"
    if not location.is_dir():
        raise DemonstrationError(f"Minari dataset {dataset!r}: not found at {location}")
    try:
        return minari.MinariDataset(location)
    except (ValueError, OSError, KeyError) as exc:
        raise DemonstrationError(f"Minari dataset {dataset!r} at {location}: {exc}") from None


def from_minari(
    dataset: str | MinariDataset,
    *,
    data_path: str | os.PathLike[str] | None = None,
    rate_hz: float | None = None,
) -> Demonstrations:
    """Read demonstrations from a Minari dataset (an id or an opened ``MinariDataset``).

    A dataset written by ``to_minari`` comes back exactly as it was exported. Any other dataset
    with 1-D Box spaces is imported too: each episode's final observation (which no action
    follows) is dropped, ``t = k / rate_hz`` (``rate_hz`` is then required), channels are named
    ``o0, o1, ...`` and ``a0, a1, ...``.

    Raises:
        DemonstrationError: naming the dataset, episode and field if anything is missing or
            malformed.
    """
    dataset = _open(dataset, data_path)
    header = dataset.storage.metadata.get(METADATA_KEY)
    try:
        if header is None:
            return _from_foreign(dataset, rate_hz)
        return _from_lab(dataset, _meta.decode(header))
    except DemonstrationError as exc:
        raise DemonstrationError(f"Minari dataset {dataset.id!r}: {exc}") from None
    except (OSError, KeyError) as exc:  # h5py on a damaged file, a missing episode group
        raise DemonstrationError(
            f"Minari dataset {dataset.id!r} at {dataset.spec.data_path}: unreadable ({exc!r})"
        ) from None


def _from_lab(dataset: MinariDataset, header: _meta.Header) -> Demonstrations:
    cameras = list(header.metadata.get("cameras", {}))
    groups = {name: tuple(members) for name, members in header.metadata.get("sensor_groups", {}).items()}
    width = len(header.metadata["observation_names"])
    trajectories = []
    for episode in dataset.iterate_episodes():
        i = int(episode.id)
        if not 0 <= i < len(header.trajectories):
            raise DemonstrationError(f"episode {i} is not described by the {METADATA_KEY!r} header")
        entry = header.trajectories[i]
        where = f"episode {i} ({entry.name!r})"
        infos = episode.infos or {}
        # Version 1 kept a trajectory's frames in infos; version 2 keeps them in observations.
        optional = [f for f in entry.fields if f == "states" or (f == "images" and header.version == 1)]
        missing = [key for key in ("t", "action", *optional) if key not in infos]
        if missing:
            raise DemonstrationError(f"{where}: infos lacks {missing}")
        actions = np.asarray(infos["action"])
        # The steps' actions duplicate all but the last row of infos["action"]; they must agree.
        steps = np.asarray(episode.actions).astype(actions.dtype)  # stored in the space's dtype
        if steps.shape != actions[:-1].shape or steps.tobytes() != actions[:-1].tobytes():
            raise DemonstrationError(
                f"{where}: actions of shape {steps.shape} differ from infos['action'][:-1] of "
                f"shape {actions[:-1].shape}"
            )
        observations, images = episode.observations, None
        if header.version == 1 and "images" in entry.fields:
            images = {_meta.V1_CAMERA: infos["images"]}
        elif cameras:
            observations, images = _split_observations(observations, groups, cameras, width, len(actions), where)
        try:
            trajectories.append(Trajectory(
                t=infos["t"],
                observations=observations,
                actions=actions,
                states=infos.get("states") if "states" in entry.fields else None,
                images=images,
                info=entry.info,
                name=entry.name,
            ))
        except DemonstrationError as exc:
            raise DemonstrationError(f"{where}: {exc}") from None
    if len(trajectories) != len(header.trajectories):
        raise DemonstrationError(f"the {METADATA_KEY!r} header describes {len(header.trajectories)} trajectories "
                                 f"but the dataset holds {len(trajectories)} episodes")
    return Demonstrations(trajectories=tuple(trajectories), **header.metadata)


def _split_observations(observations: Any, groups: dict[str, tuple[str, ...]], cameras: list[str], width: int,
                        n_rows: int, where: str) -> tuple[np.ndarray, dict[str, Any]]:
    """A Dict observation back into the observation vector and the per-camera frames."""
    columns = _group_columns(groups, width)
    keys = [name for name, _ in columns] + cameras
    if not isinstance(observations, dict) or sorted(observations) != sorted(keys):
        found = sorted(observations) if isinstance(observations, dict) else type(observations).__name__
        raise DemonstrationError(f"{where}: observations hold {found}; expected a dict with keys {sorted(keys)}")
    parts = []
    for name, cols in columns:
        part = np.asarray(observations[name])
        if part.shape != (n_rows, cols.stop - cols.start):
            raise DemonstrationError(
                f"{where}: observations[{name!r}] has shape {part.shape}; expected "
                f"({n_rows}, {cols.stop - cols.start}), one row per entry of t"
            )
        parts.append(part)
    vector = np.concatenate(parts, axis=1) if parts else np.zeros((n_rows, 0))
    return vector, {camera: observations[camera] for camera in cameras}


def _from_foreign(dataset: MinariDataset, rate_hz: float | None) -> Demonstrations:
    import gymnasium as gym

    if rate_hz is None:
        raise DemonstrationError(
            f"not written by lab.data.to_minari (no {METADATA_KEY!r} metadata); "
            "pass rate_hz= to import it"
        )
    spaces = {"observation_space": dataset.observation_space, "action_space": dataset.action_space}
    for name, space in spaces.items():
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise DemonstrationError(f"{name} is {space}; only 1-D Box spaces can be imported")
    trajectories = []
    for episode in dataset.iterate_episodes():
        actions = np.asarray(episode.actions)
        where = f"episode {int(episode.id)}"
        try:
            trajectories.append(Trajectory(
                t=np.arange(len(actions)) / float(rate_hz),
                observations=np.asarray(episode.observations)[: len(actions)],
                actions=actions,
                name=f"episode_{int(episode.id)}",
            ))
        except DemonstrationError as exc:
            raise DemonstrationError(f"{where}: {exc}") from None
    env_spec = dataset.spec.env_spec
    return Demonstrations(
        trajectories=tuple(trajectories),
        observation_names=tuple(f"o{j}" for j in range(dataset.observation_space.shape[0])),
        action_names=tuple(f"a{j}" for j in range(dataset.action_space.shape[0])),
        rate_hz=rate_hz,
        env_id=env_spec.id if env_spec is not None else "",
        source=f"minari:{dataset.id}",
    )
