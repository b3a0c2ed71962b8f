"""Schaal's cart-pole (001, Fig. 1b): balance a pole on a cart by a horizontal force.

Model ``models/cartpole/``; task ``balance`` (``lab/CartPole-v0``); expert ``lqr``.
"""

from lab.domains.cartpole.experts import lqr_expert
from lab.domains.cartpole.tasks import CartPoleBalance, CartPoleConfig
from lab.domains.suite import Domain, Expert, SuiteTask, register

DOMAIN = register(Domain(
    name="cartpole",
    model="cartpole",
    description="Schaal's cart-pole: force command, 60 Hz (001 Fig. 1b)",
    tasks=(SuiteTask("balance", "lab/CartPole-v0", "lab.domains.cartpole.tasks:CartPoleBalance",
                "balance from a small tilt; reward -(s^T Q s + R F^2) with 001's Q and R"),),
    experts=(Expert("lqr", lqr_expert, "LQR, Q = diag(1.25, 1, 12, 0.25), R = 0.01 (001)"),),
))

__all__ = ["DOMAIN", "CartPoleBalance", "CartPoleConfig", "lqr_expert"]
