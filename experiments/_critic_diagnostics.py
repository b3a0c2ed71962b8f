"""Per-trial diagnostics of a swing-up critic against the task's optimal value V*
(``lab.domains.pendulum.optimal_value``), as ``learning_run`` trial measures (issue 19).

After each real trial (once the critic has learned from it):

- ``critic_error_visited``: RMSE of the critic's V against V* over the states the trial visited;
- ``critic_error_grid``: the same over a fixed grid of the region the task reaches
  (``GRID_THETA`` x ``GRID_OMEGA``: every angle, |θ̇| <= ``GRID_OMEGA_MAX``);
- ``critic_coverage``: the fraction of visited states where a trusted receptive field is active
  (``critic.covers``; 1 for a critic without fields);
- ``critic_coverage_grid``: the same over the grid: how much of the task's region the critic
  represents at all, i.e. how widely the learner has explored;
- ``critic_fields``: the critic's number of receptive fields (0 for a critic without fields).

V* is computed once per process (``optimal_value()`` at its defaults, a 301 x 301 grid, ~6 s).

What the value-gradient policy ``u = u_max tanh(B·∇V / c)`` makes of the critic (issue 38: the
grid error does not separate a critic that learns from one that does not; the policy acts on
∇V, not on V), over the states the trial visited, with the pendulum's true ``B = ∂f/∂u`` for
both V and V* (so that the measure is the critic's, not the learned model's):

- ``greedy_sign_agreement``: the fraction of states where the critic's greedy torque has the
  sign of V*'s (B has one non-zero entry, on θ̈, so this is the sign of ∂V/∂θ̇ against ∂V*/∂θ̇);
- ``greedy_action_error``: the mean |u(∇V) − u(∇V*)| (N m);
- ``gradient_cosine``: the mean cosine between ∇V and ∇V* (0 where either is 0).

∇V* is the central difference of V*'s bilinear interpolant over one grid cell each way (V* is
piecewise bilinear: a smaller step would read one cell's slope, a larger one smooth it more).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from lab.data import Trajectory
from lab.domains.pendulum.optimal_value import OptimalValue, optimal_value

GRID_THETA, GRID_OMEGA, GRID_OMEGA_MAX = 48, 25, 6.0  # the region a swing-up from hanging reaches (|θ̇| < 6 rad/s)
DIAGNOSTICS = ("critic_error_visited", "critic_error_grid", "critic_coverage", "critic_coverage_grid", "critic_fields")


@functools.cache
def true_value() -> OptimalValue:
    return optimal_value()


def diagnostic_grid() -> np.ndarray:
    theta, omega = np.meshgrid(np.linspace(-np.pi, np.pi, GRID_THETA, endpoint=False),
                               np.linspace(-GRID_OMEGA_MAX, GRID_OMEGA_MAX, GRID_OMEGA), indexing="ij")
    return np.stack([theta.ravel(), omega.ravel()], axis=1)


GREEDY_DIAGNOSTICS = ("greedy_sign_agreement", "greedy_action_error", "gradient_cosine")


def optimal_gradient(states: np.ndarray) -> np.ndarray:
    """∇V* (n, 2) at ``states`` (n, 2): central differences over one grid cell (module docstring)."""
    value = true_value()
    h = np.array([value.theta[1] - value.theta[0], value.omega[1] - value.omega[0]])
    gradient = np.empty((len(states), 2))
    for k in range(2):
        step = np.zeros(2)
        step[k] = h[k]
        gradient[:, k] = (value(states + step) - value(states - step)) / (2.0 * h[k])
    return gradient


def greedy_measures(agent) -> dict[str, Callable[[Trajectory], float]]:
    """Per-trial measures of what ``agent``'s value-gradient policy makes of its critic against
    V* (module docstring), named ``GREEDY_DIAGNOSTICS``: computed once per trial, all three."""
    from lab.domains.pendulum.dynamics import PendulumDynamics

    b = float(np.asarray(PendulumDynamics().jacobian_u(np.zeros(2), np.zeros(1)))[1, 0])  # ∂θ̈/∂u; ∂θ̇/∂u = 0
    last: dict[bytes, dict[str, float]] = {}  # the trial measured last, by its states (an id may be reused)

    def measure(trajectory: Trajectory) -> dict[str, float]:
        states = np.ascontiguousarray(trajectory.states, dtype=np.float64)[:, :2]
        key = states.tobytes()
        if key not in last:
            grad = np.array([agent.critic.gradient(x) for x in states]).reshape(len(states), 2)
            grad_star = optimal_gradient(states)
            u = agent.u_max * np.tanh(b * grad[:, 1] / agent.c)
            u_star = agent.u_max * np.tanh(b * grad_star[:, 1] / agent.c)
            norms = np.linalg.norm(grad, axis=1) * np.linalg.norm(grad_star, axis=1)
            cosine = np.divide(np.sum(grad * grad_star, axis=1), norms, out=np.zeros(len(states)), where=norms > 0)
            last.clear()
            last[key] = {"greedy_sign_agreement": float(np.mean(np.sign(u) == np.sign(u_star))),
                         "greedy_action_error": float(np.mean(np.abs(u - u_star))),
                         "gradient_cosine": float(np.mean(cosine))}
        return last[key]

    return {name: (lambda trajectory, name=name: measure(trajectory)[name]) for name in GREEDY_DIAGNOSTICS}


def critic_measures(critic) -> dict[str, Callable[[Trajectory], float]]:
    """Per-trial measures (``learning_run``'s ``trial_measures``) of ``critic`` against V*
    (module docstring), named ``DIAGNOSTICS``."""
    value = true_value()
    grid = diagnostic_grid()
    grid_truth = value(grid)

    def rmse(states: np.ndarray, truth: np.ndarray) -> float:
        return float(np.sqrt(np.mean((np.array([critic.value(x) for x in states]) - truth) ** 2)))

    def covered(states: np.ndarray) -> float:
        if not hasattr(critic, "covers"):
            return 1.0
        return float(np.mean([critic.covers(x) for x in states]))

    def fields(trajectory: Trajectory) -> float:
        return float(critic.rfwr_.n_fields) if hasattr(critic, "rfwr_") else 0.0

    return {
        "critic_error_visited": lambda trajectory: rmse(trajectory.states, value(trajectory.states)),
        "critic_error_grid": lambda trajectory: rmse(grid, grid_truth),
        "critic_coverage": lambda trajectory: covered(trajectory.states),
        "critic_coverage_grid": lambda trajectory: covered(grid),
        "critic_fields": fields,
    }
