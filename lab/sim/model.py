"""Finding and compiling the lab's MJCF models.

Models live in the repository's top-level ``models/`` folder, one folder per model in the
style of mujoco_menagerie (``models/<name>/<name>.xml``, the bare model, and ``scene.xml``,
which includes it and adds floor, light and sky); an installed wheel carries the same files as
``lab/models``. A model is addressed by name (``"cartpole"`` -> ``models/cartpole/scene.xml``)
or by an explicit path. Compilation goes through ``mujoco.MjSpec`` so
that callers can edit a model procedurally (sensor delays, generated scenery) before it
compiles, without string surgery on XML.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path

import mujoco

from lab.resources import resource_dir
from lab.sim.errors import ModelError

# MJCF interp="linear": delayed readings interpolate between stored physics-step samples, so a
# delay that is a whole number of timesteps reads a stored sample exactly even when the float
# clock drifts by an ulp (zero-order hold would then jump back a whole step).
_INTERP_LINEAR = 1


def models_dir() -> Path:
    """The folder holding the MJCF models (inside the wheel, or the repository's ``models/``)."""
    try:
        return resource_dir("models")
    except FileNotFoundError as exc:
        raise ModelError(str(exc)) from None


def list_models() -> list[str]:
    """Names of the models: the folders of ``models/`` holding ``<name>/<name>.xml``."""
    return sorted(p.parent.name for p in models_dir().glob("*/*.xml") if p.stem == p.parent.name)


def model_folder(name: str) -> Path:
    """The folder of model ``name`` (its MJCF, scene, assets and README page)."""
    folder = models_dir() / name
    if not (folder / f"{name}.xml").is_file():
        raise ModelError(f"unknown model {name!r}; available: {', '.join(list_models())}")
    return folder


def model_path(name_or_path: str | Path, *, scene: bool = True) -> Path:
    """Resolve a model name (``"cartpole"``) to its ``scene.xml`` (``scene=False``: the bare
    ``<name>.xml``), or check a path to an existing MJCF file."""
    path = Path(name_or_path)
    if path.suffix == ".xml" or path.parent != Path("."):
        if not path.is_file():
            raise ModelError(f"MJCF file not found: {path}")
        return path
    folder = model_folder(str(name_or_path))
    path = folder / ("scene.xml" if scene else f"{name_or_path}.xml")
    if not path.is_file():
        raise ModelError(f"model {name_or_path!r} has no {path.name} in {folder}")
    return path


MAX_HISTORY_SAMPLES = 2**24  # MuJoCo's limit on a sensor's history buffer


def _one_line(error: BaseException) -> str:
    """MuJoCo's message (which names the element on a second line) on one line."""
    return "; ".join(line.strip() for line in str(error).splitlines() if line.strip())


def history_samples(delay: float, timestep: float) -> int:
    """Length of the sensor history buffer MuJoCo needs to serve readings ``delay`` s old."""
    # One sample per physics step; two spare so interpolation always has a bracket.
    return math.ceil(delay / timestep - 1e-9) + 2


def load_model(
    name_or_path: str | Path,
    *,
    sensor_delays: Mapping[str, float] | None = None,
    edit: Callable[[mujoco.MjSpec], None] | None = None,
) -> mujoco.MjModel:
    """Compile a domain's MJCF into an ``MjModel``.

    Args:
        name_or_path: a model name from ``list_models()`` (its scene is loaded) or a path to
            an MJCF file.
        sensor_delays: seconds of delay per sensor name, implemented by MuJoCo's own sensor
            history (``delay``/``nsample``), so readings are exactly ``delay`` seconds old.
        edit: a function that modifies the ``MjSpec`` before compilation (procedural models).

    Raises:
        ModelError: the file is missing, does not parse or compile (MuJoCo's message with its
            element and line is included), or a delayed sensor does not exist.
    """
    path = model_path(name_or_path)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise ModelError(f"{path}: {_one_line(exc)}") from None
    for sensor_name, delay in (sensor_delays or {}).items():
        if not (math.isfinite(delay) and delay >= 0):
            raise ModelError(f"{path}: delay for sensor {sensor_name!r} must be finite and >= 0, got {delay}")
        sensor = spec.sensor(sensor_name)
        if sensor is None:
            names = [s.name for s in spec.sensors]
            raise ModelError(f"{path}: no sensor named {sensor_name!r} to delay; sensors: {names}")
        if delay > 0:
            samples = delay / spec.option.timestep
            if not samples <= MAX_HISTORY_SAMPLES - 2:
                raise ModelError(f"{path}: delay for sensor {sensor_name!r} of {delay:g} s is {samples:.3g} physics "
                                 f"steps; MuJoCo's sensor history holds at most {MAX_HISTORY_SAMPLES}")
            sensor.delay = delay
            sensor.nsample = max(sensor.nsample, history_samples(delay, spec.option.timestep))
            sensor.interp = _INTERP_LINEAR
    if edit is not None:
        edit(spec)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ModelError(f"{path}: {_one_line(exc)}") from None
    if not (math.isfinite(model.opt.timestep) and model.opt.timestep > 0):  # MuJoCo compiles it, then fails
        raise ModelError(f"{path}: <option timestep> must be a finite positive number of seconds, "
                         f"got {model.opt.timestep}")
    return model


def generate_main(folder: Path, outputs: Callable[[], Mapping[str, bytes]], doc: str, argv=None) -> int:
    """The command line of a procedural model's ``generate.py`` (``models/<name>/``): write the
    files ``outputs()`` returns (``{name: bytes}``) into ``folder``, or with ``--check`` exit 1
    naming the committed files that differ from them."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed files instead of writing")
    args = parser.parse_args(argv)
    stale = []
    for name, data in outputs().items():
        path = folder / name
        if args.check:
            if not path.is_file() or path.read_bytes() != data:
                stale.append(name)
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    if stale:
        where = f"models/{folder.name}"
        print(f"{where}: {stale} differ from what generate.py writes; run python {where}/generate.py", file=sys.stderr)
        return 1
    return 0
