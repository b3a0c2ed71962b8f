"""Tests of the domain packages; ``model_generator`` loads a model folder's ``generate.py``."""

from __future__ import annotations

import importlib.util

from lab.sim import model_folder


def model_generator(model: str):
    """The ``generate.py`` module of ``models/<model>/`` (it writes that folder's MJCF)."""
    spec = importlib.util.spec_from_file_location(f"{model}_generate", model_folder(model) / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
