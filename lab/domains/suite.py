"""The suite: one registry of the lab's domains, keyed consistently.

A ``Domain`` names its model folder (``models/<model>/``), its tasks (each a Gymnasium env id
over a ``lab.envs.MujocoEnv`` subclass) and its experts. Each domain package registers itself
(``lab/domains/<name>/__init__.py`` calls :func:`register`); ``lab.domains`` imports every
domain package, so importing it fills the suite. A name given to :func:`task` may be an env id
(``lab/CartPole-v0``), a domain (``cartpole``: its first task) or ``domain/task``
(``cartpole/balance``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from lab.envs import registry as env_registry
from lab.policy import Policy


@dataclass(frozen=True)
class SuiteTask:
    """One task of a domain: a registered env id over an env class."""

    name: str  # e.g. "balance"
    env_id: str  # e.g. "lab/CartPole-v0"
    entry_point: str  # "module:Class", the env class (a lab.envs.MujocoEnv subclass)
    description: str
    domain: str = ""  # filled in by register()


@dataclass(frozen=True)
class Expert:
    """A demonstrator of a domain: ``build(env) -> Policy``."""

    name: str
    build: Callable[[Any], Policy]
    description: str
    # Config overrides for the env the expert demonstrates in (e.g. start near its goal).
    env_overrides: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Domain:
    """A domain: its model folder, tasks and experts (the first expert is the default)."""

    name: str
    model: str  # folder under models/ (models/<model>/<model>.xml, scene.xml, README.md)
    description: str
    tasks: tuple[SuiteTask, ...]
    experts: tuple[Expert, ...] = ()

    def task(self, name: str) -> SuiteTask:
        for t in self.tasks:
            if t.name == name:
                return t
        raise KeyError(f"domain {self.name!r} has no task {name!r}; tasks: {[t.name for t in self.tasks]}")

    def expert(self, name: str | None = None) -> Expert:
        if not self.experts:
            raise KeyError(f"domain {self.name!r} has no expert")
        if name is None:
            return self.experts[0]
        for e in self.experts:
            if e.name == name:
                return e
        raise KeyError(f"domain {self.name!r} has no expert {name!r}; experts: {[e.name for e in self.experts]}")


_DOMAINS: dict[str, Domain] = {}


def register(domain: Domain) -> Domain:
    """Add ``domain`` to the suite and register its tasks' env ids with the lab and Gymnasium."""
    if domain.name in _DOMAINS:
        raise ValueError(f"domain {domain.name!r} is already registered")
    if not domain.tasks:
        raise ValueError(f"domain {domain.name!r} declares no task")
    tasks = tuple(SuiteTask(t.name, t.env_id, t.entry_point, t.description, domain=domain.name) for t in domain.tasks)
    domain = Domain(domain.name, domain.model, domain.description, tasks, tuple(domain.experts))
    for t in tasks:
        env_registry.register(t.env_id, entry_point=t.entry_point)
    _DOMAINS[domain.name] = domain
    return domain


def domains() -> list[Domain]:
    return [_DOMAINS[k] for k in sorted(_DOMAINS)]


def domain(name: str) -> Domain:
    if name not in _DOMAINS:
        raise KeyError(f"unknown domain {name!r}; known: {sorted(_DOMAINS)}")
    return _DOMAINS[name]


def tasks() -> list[SuiteTask]:
    return sorted((t for d in _DOMAINS.values() for t in d.tasks), key=lambda t: t.env_id)


def list_envs() -> list[str]:
    """The env ids of every task, sorted."""
    return [t.env_id for t in tasks()]


def task(name: str) -> SuiteTask:
    """A task by env id, domain name (its first task) or ``domain/task``."""
    for t in tasks():
        if name == t.env_id:
            return t
    if name in _DOMAINS:
        return _DOMAINS[name].tasks[0]
    domain_name, sep, task_name = name.partition("/")
    if sep and domain_name in _DOMAINS:
        return _DOMAINS[domain_name].task(task_name)
    raise KeyError(f"unknown environment {name!r}; env ids: {list_envs()}, domains: {sorted(_DOMAINS)} "
                   "(or domain/task)")


def make(name: str, **config) -> gym.Env:
    """Build a task's env by env id, domain name or ``domain/task`` (see ``lab.envs.make``)."""
    return env_registry.make(task(name).env_id, **config)


def make_expert(name: str, env, expert: str | None = None) -> Policy:
    """The default expert (or the one named ``expert``) of the domain of ``name`` (an env id,
    domain or ``domain/task``), built for ``env``."""
    return domain(task(name).domain).expert(expert).build(env)
