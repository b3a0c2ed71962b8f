"""The lab's environment registry, mirrored into Gymnasium's.

``lab.make("lab/CartPole-v0", **config)`` is ``gymnasium.make`` with the lab's registrations
loaded: the env comes wrapped in Gymnasium's time limit (from the config's episode length),
order enforcing and passive checker. Plain Gymnasium users can write
``gymnasium.make("lab.envs:lab/CartPole-v0")``, which imports this package first.
"""

from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass

import gymnasium as gym


@dataclass(frozen=True)
class EnvEntry:
    env_id: str
    domain: str  # the model / short name, e.g. "cartpole"
    entry_point: str  # "module:Class"
    max_episode_steps: int
    description: str


_ENTRIES: dict[str, EnvEntry] = {}


def register(env_id: str, *, domain: str, entry_point: str, max_episode_steps: int, description: str) -> None:
    """Register an environment with the lab and with Gymnasium."""
    if env_id in _ENTRIES:
        raise ValueError(f"environment {env_id!r} is already registered")
    _ENTRIES[env_id] = EnvEntry(env_id, domain, entry_point, max_episode_steps, description)
    gym.register(id=env_id, entry_point=entry_point, max_episode_steps=max_episode_steps)


def list_envs() -> list[str]:
    return sorted(_ENTRIES)


def entries() -> list[EnvEntry]:
    return [_ENTRIES[k] for k in list_envs()]


def resolve(name: str) -> EnvEntry:
    """An entry by env id (``lab/CartPole-v0``) or domain name (``cartpole``)."""
    if name in _ENTRIES:
        return _ENTRIES[name]
    matches = [e for e in _ENTRIES.values() if e.domain == name]
    if len(matches) == 1:
        return matches[0]
    raise KeyError(f"unknown environment {name!r}; known: {list_envs()} (or domains {sorted({e.domain for e in _ENTRIES.values()})})")


def make(name: str, **kwargs) -> gym.Env:
    """Build a registered environment by id or domain name; ``kwargs`` override config fields
    (and may set ``render_mode`` and ``max_episode_steps``). The time limit follows the
    config's ``episode_seconds * control_rate_hz`` unless ``max_episode_steps`` is given."""
    entry = resolve(name)
    if "max_episode_steps" not in kwargs and ({"episode_seconds", "control_rate_hz"} & set(kwargs)):
        module, _, cls = entry.entry_point.partition(":")
        env_class = getattr(importlib.import_module(module), cls)
        config = kwargs.get("config") or env_class.config_class()
        timing = {k: kwargs[k] for k in ("episode_seconds", "control_rate_hz") if k in kwargs}
        kwargs["max_episode_steps"] = dataclasses.replace(config, **timing).max_episode_steps
    return gym.make(entry.env_id, **kwargs)
