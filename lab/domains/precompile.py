"""Compile the lab's numba kernels into their on-disk cache once, before anything needs them.

Numba compiles a kernel the first time it is called with new argument types and keeps the
machine code on disk (``cache=True``, in ``NUMBA_CACHE_DIR``: see ``lab/__init__.py``). On a
fresh machine the first sweep would compile them in every worker at once: measured here, ~2 min
in each of the two workers and ~150 MB more memory each, which took a quick ``lab reproduce``
from 146 s to 268 s. ``lab compile`` (run by ``make install``, so by ``make reproduce`` and
``make test`` on a fresh machine) compiles them in one process instead; everything after loads
them from the cache in about a second.

It runs one short learning run of each kind the experiments run, on the MJCF pendulum: the
RFWR critic, model and actor, primed, with a DYNA mental trial (the RFWR kernels, the agent's
compiled step, its native trial with MuJoCo's stepping and its mental trial, the critic's
end-of-trial fit, its evaluation at read-only states), and Doya's RBF critic with the true
model and the value-gradient policy; N4SID's prediction-error recursion; and the arm's
operational-space servo (a few control steps of the arm-held pole).
"""

from __future__ import annotations

import time

import numpy as np

import lab
from lab.domains.pendulum.constants import CONTROL_RATE_HZ, MAX_TORQUE
from lab.domains.pendulum.dynamics import PendulumDynamics
from lab.learners.ctd.agent import CTDAgent
from lab.learners.ctd.critics import LinearCritic, PeriodicRBF
from lab.learners.ctd.dyna import learning_run
from lab.learners.policy_id.subspace import prediction_errors

__all__ = ["compile_kernels"]


def compile_kernels() -> float:
    """Compile (or load) every kernel the experiments use; returns the seconds it took."""
    start = time.perf_counter()
    steps = 30
    env = lab.make("pendulum", max_episode_steps=steps)
    dt = 1.0 / CONTROL_RATE_HZ
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.uniform(-np.pi, np.pi, 50), rng.uniform(-4.0, 4.0, 50)])
    actions = rng.uniform(-MAX_TORQUE, MAX_TORQUE, (50, 1))
    learned = CTDAgent(dt=dt, u_max=MAX_TORQUE, seed=0).prime_actor(states, actions).prime_model(states, actions)
    features = PeriodicRBF()
    doya = CTDAgent(dt=dt, u_max=MAX_TORQUE, critic=LinearCritic(features, features.n_features),
                    model=PendulumDynamics(), control="value_gradient", seed=0)
    for agent in (learned, doya):
        learning_run(env, agent, trials=2, steps=steps, mental_trials=1 if agent is learned else 0,
                     mental_start=(np.pi, 0.05), seed=0)
    env.close()
    # The critic diagnostics (experiments/_critic_diagnostics.py) evaluate the critic at single
    # states, a grid's rows and a trajectory's read-only rows: two more signatures.
    frozen = states[2:4].copy()  # other states than the writable ones: the critic caches by value
    frozen.flags.writeable = False
    for x in (*states[:2], *frozen):
        learned.critic.value(x)
    u, y = rng.standard_normal((40, 2)), rng.standard_normal((40, 1))  # N4SID's prediction-error refinement
    prediction_errors(np.eye(2) * 0.5, np.ones((2, 2)), np.ones((1, 2)), np.zeros((1, 2)), np.zeros((2, 1)), [u], [y])
    arm = lab.make("lab/ArmPole-v0")
    arm.reset(seed=0)
    for _ in range(3):
        arm.step(np.zeros(2))
    arm.close()
    return time.perf_counter() - start
