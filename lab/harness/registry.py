"""Finding experiments: every module in ``experiments/`` that defines ``EXPERIMENT``.

Extra folders can be added with ``LAB_EXPERIMENTS_PATH`` (``os.pathsep``-separated), for a
user's own experiments. Modules are loaded from their files, so a worker process (joblib or a
Dask worker) finds an experiment by name exactly as the parent did.

Experiment modules share helpers through modules whose names start with ``_`` (e.g.
``experiments/_swingup.py``), imported as ``lab_experiments._swingup``: importing
``lab.harness`` installs ``lab_experiments`` as a package whose path is the experiment folders,
so the same import works under ``lab run`` and when a module runs as a script.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import sys
import types
from pathlib import Path

from lab.harness.experiment import Experiment
from lab.resources import resource_dir

_CACHE: dict[Path, Experiment | None] = {}
PACKAGE = "lab_experiments"  # the package experiment modules and their shared helpers load into


def experiment_dirs() -> list[Path]:
    dirs = [resource_dir("experiments")]
    for extra in filter(None, os.environ.get("LAB_EXPERIMENTS_PATH", "").split(os.pathsep)):
        dirs.append(Path(extra))
    return dirs


def install_package() -> types.ModuleType:
    """``lab_experiments``: a package over the experiment folders (kept current with
    ``LAB_EXPERIMENTS_PATH``), so that ``import lab_experiments._swingup`` finds the helper."""
    package = sys.modules.get(PACKAGE)
    if package is None:
        package = types.ModuleType(PACKAGE, "The lab's experiment modules and their shared helpers.")
        package.__path__ = []
        sys.modules[PACKAGE] = package
    package.__path__[:] = [str(d) for d in experiment_dirs()]
    return package


def load_file(path: Path) -> Experiment | None:
    """The ``EXPERIMENT`` a module file defines (None if it defines none)."""
    path = Path(path).resolve()
    if path not in _CACHE:
        install_package()
        if str(path.parent) not in sys.modules[PACKAGE].__path__:
            sys.modules[PACKAGE].__path__.append(str(path.parent))  # a file outside the folders
        module_name = f"{PACKAGE}.{path.stem}"
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        spec.loader.exec_module(module)
        experiment = getattr(module, "EXPERIMENT", None)
        if experiment is not None:
            if not isinstance(experiment, Experiment):
                raise TypeError(f"{path}: EXPERIMENT must be a lab.harness.Experiment")
            experiment = dataclasses.replace(experiment, source_file=str(path))
        _CACHE[path] = experiment
    return _CACHE[path]


def list_experiments() -> list[Experiment]:
    found: dict[str, Experiment] = {}
    for folder in experiment_dirs():
        for path in sorted(folder.glob("*.py")):
            if path.name.startswith("_"):
                continue
            experiment = load_file(path)
            if experiment is None:
                continue
            if experiment.name in found:
                raise ValueError(f"experiment {experiment.name!r} defined twice: {found[experiment.name].source_file} and {path}")
            found[experiment.name] = experiment
    return sorted(found.values(), key=lambda e: e.name)


def get_experiment(name: str) -> Experiment:
    experiments = {e.name: e for e in list_experiments()}
    if name not in experiments:
        raise KeyError(f"unknown experiment {name!r}; known: {sorted(experiments)}")
    return experiments[name]


install_package()
