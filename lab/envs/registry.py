"""Registering env ids with Gymnasium, and making envs by id.

The suite (``lab.domains``) registers each task's env id here; ``make(env_id, **config)`` is
``gymnasium.make`` with the time limit following the config: the env comes wrapped in
Gymnasium's time limit (from the config's episode length) and order enforcing. Gymnasium's
passive env checker is off (``disable_env_checker=True``): it is one more wrapper layer on
every step, and the suite's tests run Gymnasium's full ``check_env`` on every task instead.
This module knows no domain.
"""

from __future__ import annotations

import dataclasses
import importlib

import gymnasium as gym

_ENTRY_POINTS: dict[str, str] = {}


def env_class(entry_point: str) -> type:
    """The class an ``"module:Class"`` entry point names."""
    module, _, name = entry_point.partition(":")
    return getattr(importlib.import_module(module), name)


def register(env_id: str, *, entry_point: str) -> None:
    """Register ``env_id`` with Gymnasium, its time limit from the env's default config."""
    if env_id in _ENTRY_POINTS:
        raise ValueError(f"environment {env_id!r} is already registered")
    steps = env_class(entry_point).config_class().max_episode_steps
    _ENTRY_POINTS[env_id] = entry_point
    known = gym.registry.get(env_id)
    if known is not None and (known.entry_point, known.max_episode_steps, known.disable_env_checker) == (
            entry_point, steps, True):
        return  # registered already by `import lab` (lab/domains/env_ids.json), identically
    gym.register(id=env_id, entry_point=entry_point, max_episode_steps=steps, disable_env_checker=True)


def registered() -> list[str]:
    return sorted(_ENTRY_POINTS)


def make(env_id: str, **kwargs) -> gym.Env:
    """Build the env registered as ``env_id``; ``kwargs`` override config fields (and may set
    ``render_mode`` and ``max_episode_steps``). The time limit follows the config's
    ``episode_seconds * control_rate_hz`` unless ``max_episode_steps`` is given."""
    if env_id not in _ENTRY_POINTS:
        raise KeyError(f"unknown environment {env_id!r}; registered: {registered()} (import lab.domains to register "
                       "the lab's domains)")
    modes = env_class(_ENTRY_POINTS[env_id]).metadata["render_modes"]
    if kwargs.get("render_mode") not in (None, *modes):
        # Gymnasium would wrap an rgb_array env in its pygame window for "human" and fail at
        # reset; the lab is headless: render frames and write videos instead (lab render).
        raise ValueError(f"{env_id}: render_mode must be one of {modes} or None, got {kwargs['render_mode']!r} "
                         "(the lab renders off-screen; `lab render` writes videos)")
    if "max_episode_steps" not in kwargs and ({"episode_seconds", "control_rate_hz"} & set(kwargs)):
        config = kwargs.get("config") or env_class(_ENTRY_POINTS[env_id]).config_class()
        timing = {k: kwargs[k] for k in ("episode_seconds", "control_rate_hz") if k in kwargs}
        kwargs["max_episode_steps"] = dataclasses.replace(config, **timing).max_episode_steps
    return gym.make(env_id, **kwargs)
