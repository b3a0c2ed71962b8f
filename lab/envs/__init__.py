"""Environments: one module per domain, each a Gymnasium ``Env`` over its MJCF model.

Importing this package registers every domain (``lab.list_envs()``).
"""

from lab.envs.base import EnvConfig, MujocoEnv
from lab.envs.cartpole import CartPoleConfig, CartPoleEnv
from lab.envs.pendulum import PendulumConfig, PendulumEnv
from lab.envs.registry import entries, list_envs, make, register, resolve
from lab.paper_facts import CARTPOLE, PENDULUM

register(
    "lab/CartPole-v0",
    domain="cartpole",
    entry_point="lab.envs.cartpole:CartPoleEnv",
    max_episode_steps=CartPoleConfig().max_episode_steps,
    description="Schaal's cart-pole, force command, 60 Hz (001 Fig. 1b)",
)
register(
    "lab/Pendulum-v0",
    domain="pendulum",
    entry_point="lab.envs.pendulum:PendulumEnv",
    max_episode_steps=PendulumConfig().max_episode_steps,
    description="Doya's torque-limited pendulum, |u| <= 5, 60 Hz (001 Fig. 1a)",
)

__all__ = [
    "CARTPOLE",
    "PENDULUM",
    "CartPoleConfig",
    "CartPoleEnv",
    "EnvConfig",
    "MujocoEnv",
    "PendulumConfig",
    "PendulumEnv",
    "entries",
    "list_envs",
    "make",
    "register",
    "resolve",
]
