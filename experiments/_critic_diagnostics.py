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
