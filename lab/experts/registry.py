"""Default experts per domain: how ``lab demo`` and ``lab render --policy expert`` find them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lab.experts.lqr import LQRPolicy, lqr
from lab.policy import Policy


@dataclass(frozen=True)
class ExpertEntry:
    name: str
    build: Callable[[Any], Policy]  # env -> policy
    description: str
    # Config overrides for the env the expert demonstrates in (e.g. start near its goal).
    env_overrides: dict[str, Any] = field(default_factory=dict)


def cartpole_lqr_expert(env) -> LQRPolicy:
    """Discrete-time LQR at 60 Hz on the MJCF linearisation, with 001's Q and R."""
    env = env.unwrapped
    A, B = env.linearize(np.zeros(4), np.zeros(1))
    solution = lqr(A, B, np.asarray(env.config.Q_diag), env.config.R, discrete=True)
    return LQRPolicy(solution.K, action_low=env.action_space.low, action_high=env.action_space.high)


# The balance expert's weights are ours (the papers give none for the pendulum): a unit weight
# on the angle and a small one on the rate, with R chosen so that a 0.3 rad error asks for
# about the 5 N m the motor has (Bryson's rule, max acceptable angle 0.3 rad / torque 5 N m).
PENDULUM_BALANCE_Q = (1.0 / 0.3**2, 0.1)
PENDULUM_BALANCE_R = 1.0 / 5.0**2


def pendulum_balance_expert(env) -> LQRPolicy:
    """Discrete-time LQR about the upright, saturated at the torque limit."""
    env = env.unwrapped
    A, B = env.linearize(np.zeros(2), np.zeros(1))
    solution = lqr(A, B, np.asarray(PENDULUM_BALANCE_Q), PENDULUM_BALANCE_R, discrete=True)
    return LQRPolicy(
        solution.K, action_low=env.action_space.low, action_high=env.action_space.high, angle_index=[0]
    )


def pendulum_swingup_teacher(env):
    """001's swing-up teacher: CasADi plan + time-varying LQR tracking + balance LQR catch."""
    from lab.experts.swingup import make_swingup_teacher

    return make_swingup_teacher(env)


EXPERTS: dict[str, ExpertEntry] = {
    "cartpole": ExpertEntry("lqr", cartpole_lqr_expert, "LQR, Q = diag(1.25, 1, 12, 0.25), R = 0.01 (001)"),
    "pendulum": ExpertEntry(
        "casadi-swingup",
        pendulum_swingup_teacher,
        "swing-up teacher: CasADi optimal plan, time-varying LQR tracking, LQR catch at the top",
    ),
}


def make_expert(domain: str, env) -> Policy:
    if domain not in EXPERTS:
        raise KeyError(f"no expert for domain {domain!r}; experts exist for {sorted(EXPERTS)}")
    return EXPERTS[domain].build(env)
