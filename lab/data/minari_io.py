"""Export demonstrations to, and import them from, a local Minari dataset (HDF5 storage).

Mapping. A Minari episode has one more observation than actions: step ``k`` goes from
observation ``k`` with action ``k`` to observation ``k + 1``. A trajectory of ``T`` rows
has no observation after its last action, so it becomes an episode of ``T - 1`` steps:

- ``observations`` = all ``T`` observations ``o_0 .. o_{T-1}``;
- ``actions`` = ``a_0 .. a_{T-2}``: every step is a real transition, none is padded;
- ``rewards`` = 0 (demonstrations carry none), ``terminations`` = False, ``truncations``
  True on the last step only (the recording stopped; the task did not end);
- ``infos`` has one row per observation, as Minari's own (reset info, then one per step):
  ``t`` (T,), ``action`` (T, da) with the last action ``a_{T-1}`` that no step can hold,
  and ``states`` / ``images`` when present. Infos are stored raw, so images stay lossless.

Everything else (names, units, rate, env_id, source, each trajectory's name, info and fields)
is the same JSON header the .npz format uses, under the dataset metadata key
``"lab_demonstrations"``. Arrays are stored as float64 (images uint8) and come back
bit-identical. Trajectories need ``T >= 2`` to have a step.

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


def _datasets_root(data_path: str | os.PathLike[str] | None) -> Path:
    if data_path is not None:
        return Path(data_path)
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


def _box(shape: tuple[int, ...]) -> gym.spaces.Box:
    import gymnasium as gym

    return gym.spaces.Box(low=-np.inf, high=np.inf, shape=shape, dtype=np.float64)


def _check_space(space: Any, width: int, name: str) -> gym.spaces.Box:
    import gymnasium as gym

    if space is None:
        return _box((width,))
    if not isinstance(space, gym.spaces.Box) or space.shape != (width,):
        raise DemonstrationError(
            f"{name} must be a Box of shape ({width},) to hold these demonstrations, got {space}"
        )
    return space


def _episode(traj: Trajectory) -> Any:
    from minari.data_collector.episode_buffer import EpisodeBuffer

    steps = traj.T - 1
    truncations = np.zeros(steps, dtype=bool)
    truncations[-1] = True
    infos = {"t": traj.t, "action": traj.actions}
    for name in ("states", "images"):
        if getattr(traj, name) is not None:
            infos[name] = getattr(traj, name)
    return EpisodeBuffer(
        observations=traj.observations,
        actions=traj.actions[:-1],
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
    observation_space: gym.spaces.Box | None = None,
    action_space: gym.spaces.Box | None = None,
    overwrite: bool = False,
) -> MinariDataset:
    """Write ``demos`` as a local Minari dataset and return it opened.

    Args:
        demos: the demonstrations; every trajectory needs at least two samples.
        dataset_id: Minari id, ``"[namespace/]name-v<version>"``.
        data_path: root folder of local datasets; default Minari's (``MINARI_DATASETS_PATH``).
        observation_space: defaults to an unbounded float64 Box of shape (do,).
        action_space: defaults to an unbounded float64 Box of shape (da,).
        overwrite: replace an existing dataset with this id instead of refusing.

    Raises:
        DemonstrationError: if ``demos`` fails validation, a trajectory is too short, a space
            does not fit, or the dataset exists and ``overwrite`` is False.
        ImportError: if Minari's HDF5 back end (h5py) is not installed.
    """
    import gymnasium as gym
    import minari
    from minari.dataset._storages import get_minari_storage
    from minari.dataset.minari_storage import MinariStorage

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
    observation_space = _check_space(
        observation_space, len(demos.observation_names), "observation_space")
    action_space = _check_space(action_space, len(demos.action_names), "action_space")
    # Fail on a missing back end before anything is created on disk.
    get_minari_storage(DATA_FORMAT)

    final = _datasets_root(data_path) / dataset_id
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

    # A hidden sibling, skipped by minari.list_local_datasets, renamed into place when complete.
    staging = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.", suffix=".tmp"))
    try:
        storage = MinariStorage.new(
            staging / "data",
            observation_space=observation_space,
            action_space=action_space,
            env_spec=gym.registry.get(demos.env_id) if demos.env_id else None,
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
        storage.update_episodes([_episode(traj) for traj in demos])
        _replace_dir(staging, final)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _mark_namespaces(_datasets_root(data_path), dataset_id)
    return minari.MinariDataset(final / "data")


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
    trajectories = []
    for episode in dataset.iterate_episodes():
        i = int(episode.id)
        if not 0 <= i < len(header.trajectories):
            raise DemonstrationError(f"episode {i} is not described by the {METADATA_KEY!r} header")
        entry = header.trajectories[i]
        where = f"episode {i} ({entry.name!r})"
        infos = episode.infos or {}
        optional = [f for f in entry.fields if f in ("states", "images")]
        missing = [key for key in ("t", "action", *optional) if key not in infos]
        if missing:
            raise DemonstrationError(f"{where}: infos lacks {missing}")
        actions = np.asarray(infos["action"])
        # The steps' actions duplicate all but the last row of infos["action"]; they must agree.
        steps = np.asarray(episode.actions)
        if steps.shape != actions[:-1].shape or steps.tobytes() != actions[:-1].tobytes():
            raise DemonstrationError(
                f"{where}: actions of shape {steps.shape} differ from infos['action'][:-1] of "
                f"shape {actions[:-1].shape}"
            )
        try:
            trajectories.append(Trajectory(
                t=infos["t"],
                observations=episode.observations,
                actions=actions,
                states=infos.get("states") if "states" in entry.fields else None,
                images=infos.get("images") if "images" in entry.fields else None,
                info=entry.info,
                name=entry.name,
            ))
        except DemonstrationError as exc:
            raise DemonstrationError(f"{where}: {exc}") from None
    if len(trajectories) != len(header.trajectories):
        raise DemonstrationError(f"the {METADATA_KEY!r} header describes {len(header.trajectories)} trajectories "
                                 f"but the dataset holds {len(trajectories)} episodes")
    return Demonstrations(trajectories=tuple(trajectories), **header.metadata)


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
