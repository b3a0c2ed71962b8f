"""Saving an RFWR to ``.npz`` and loading it back exactly: hyperparameters as JSON, the packed
field state as one float64 array, the update count and the generator's state; no pickle."""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lab.atomic_io import atomic_open
from lab.learners.rfwr.layout import Fields

if TYPE_CHECKING:
    from lab.learners.rfwr.learner import RFWR

FORMAT = "lab.rfwr/1"


def save(model: RFWR, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` to ``path`` (exactly that name; atomically); see ``RFWR.save``."""
    path = Path(path)
    params = {}
    for name, value in model.get_params().items():
        params[name] = np.asarray(value).tolist() if isinstance(value, (np.ndarray, list, tuple)) else _plain(value)
    arrays = {
        "format": np.array(FORMAT),
        "params": np.array(json.dumps(params)),
        "state": model.fields.rows[: model.n_fields, : model.settings.layout.stored_width].copy(),
        "n_updates": np.array(model.n_updates_, dtype=np.int64),
        "rng": np.array(json.dumps(model.rng_.bit_generator.state)),
    }
    with atomic_open(path, "wb") as file:
        np.savez(file, **arrays)
    return path


def load(cls: type[RFWR], path: str | os.PathLike[str]) -> RFWR:
    """Read a model of class ``cls`` written by :func:`save`; see ``RFWR.load``."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        with open(path, "rb") as file, np.load(file, allow_pickle=False) as npz:
            contents = {key: npz[key] for key in npz.files}
    except (zipfile.BadZipFile, zlib.error, EOFError, ValueError, OSError, AttributeError, TypeError) as exc:
        raise ValueError(f"{path}: not a readable RFWR .npz file ({type(exc).__name__}: {exc})") from None
    try:
        return _decode(cls, contents)
    except (KeyError, TypeError, ValueError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: {exc}") from None


def _decode(cls: type[RFWR], contents: dict[str, np.ndarray]) -> RFWR:
    missing = {"format", "params", "state", "n_updates", "rng"} - set(contents)
    if missing:
        raise ValueError(f"missing entries {sorted(missing)}; not written by RFWR.save")
    if str(contents["format"]) != FORMAT:
        raise ValueError(f"format {str(contents['format'])!r}, expected {FORMAT!r}")
    params = json.loads(str(contents["params"]))
    if set(params) != set(cls.PARAM_NAMES):
        raise ValueError(f"parameters {sorted(params)} do not match {sorted(cls.PARAM_NAMES)}")
    n_in, n_out = params.pop("n_in"), params.pop("n_out")
    model = cls(n_in, n_out, **params)
    layout = model.settings.layout
    state = contents["state"]
    if state.dtype != np.float64 or state.ndim != 2 or state.shape[1] != layout.stored_width:
        raise ValueError(
            f"state has dtype {state.dtype} and shape {state.shape}; expected float64 (K, {layout.stored_width})"
        )
    if not np.all(np.isfinite(state)):
        bad = np.argwhere(~np.isfinite(state))[0]
        raise ValueError(f"state of field {bad[0]} is not finite")
    K = state.shape[0]
    fields = Fields.empty(layout.width, capacity=max(16, K))
    fields.rows[:K, : layout.stored_width] = state
    fields.count = K
    fields.n_updates = int(contents["n_updates"])
    fields.boxes_stale = True  # the boxes are not saved
    model.fields = fields
    rng_state = str(contents["rng"])
    if rng_state:  # files written before the generator was made with the model have none
        model.rng_.bit_generator.state = json.loads(rng_state)
    return model


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return value
