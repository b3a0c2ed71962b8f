"""The swing-up task's optimal value function V*, by value iteration on a (θ, θ̇) grid: the
ground truth the swing-up critics are measured against (issue 19).

The task exactly as the lab defines it (``tasks.PendulumSwingUp``, ``lab.learners.ctd``): reward
``r = cos θ``, value ``V(x(t)) = ∫_t^∞ e^{−(s−t)/τ} r(x(s)) ds`` with τ = 1 s (Doya 2000), torque
``|u| ≤ MAX_TORQUE`` held over each 60 Hz control step, the equations of motion of
``dynamics.angular_acceleration`` (viscous friction included), no terminal state. V* lies in
``[−τ, τ]``.

The scheme (semi-Lagrangian, Falcone & Ferretti 2014, "Semi-Lagrangian approximation schemes
for linear and Hamilton-Jacobi equations", ch. 8): on a grid periodic in θ and bounded in θ̇
(speeds beyond ``omega_max`` are clamped to it; the task never reaches them from hanging), for
each grid state and each of ``n_actions`` torques evenly spaced in ``[−u_max, u_max]``, the
state one control step later by RK4 (``substeps`` steps) and the discounted reward over the
step by the trapezoidal rule; then

    V(x) = max_u [ Δt/2 (r(x) + γ r(x')) + γ V(x') ],   γ = e^{−Δt/τ},

with ``V(x')`` interpolated bilinearly, iterated to a fixed point. The iteration is modified
policy iteration (Puterman 1994, §6.5): the greedy maximum every ``evaluation_sweeps`` sweeps,
the greedy policy's own backup in between (one interpolation instead of ``n_actions``); it
converges to the same fixed point, the maximum being a γ-contraction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.domains.pendulum import constants
from lab.domains.pendulum.dynamics import angular_acceleration
from lab.policy import Policy

__all__ = ["OptimalValue", "GreedyPolicy", "optimal_value"]

DEFAULT_TAU = 1.0  # s, Doya 2000 (the swing-up learners' tau)


def _step(theta: np.ndarray, omega: np.ndarray, u: float | np.ndarray, dt: float, substeps: int):
    """RK4 over ``dt`` with the torque held; θ not wrapped."""
    h = dt / substeps
    for _ in range(substeps):
        k1t, k1w = omega, angular_acceleration(theta, omega, u)
        k2t, k2w = omega + 0.5 * h * k1w, angular_acceleration(theta + 0.5 * h * k1t, omega + 0.5 * h * k1w, u)
        k3t, k3w = omega + 0.5 * h * k2w, angular_acceleration(theta + 0.5 * h * k2t, omega + 0.5 * h * k2w, u)
        k4t, k4w = omega + h * k3w, angular_acceleration(theta + h * k3t, omega + h * k3w, u)
        theta = theta + h / 6 * (k1t + 2 * k2t + 2 * k3t + k4t)
        omega = omega + h / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
    return theta, omega


@dataclass(frozen=True)
class OptimalValue:
    """V* on the grid ``theta`` (periodic, ``[−π, π)``) × ``omega`` (``[−omega_max, omega_max]``),
    and how it was computed: ``values[i, j]`` is V*(theta[i], omega[j]); ``residual`` the last
    sweep's largest change (the fixed point is within ``residual γ / (1 − γ)`` of the values)."""

    theta: np.ndarray
    omega: np.ndarray
    values: np.ndarray
    actions: np.ndarray
    dt: float
    tau: float
    substeps: int
    sweeps: int
    residual: float

    def __call__(self, x) -> np.ndarray:
        """V*(x) for states ``x`` (..., 2) by bilinear interpolation (θ wrapped, θ̇ clamped)."""
        x = np.asarray(x, dtype=np.float64)
        return _interpolate(self.values, self.theta, self.omega, x[..., 0], x[..., 1])

    @property
    def gamma(self) -> float:
        return float(np.exp(-self.dt / self.tau))


def _cells(theta_grid: np.ndarray, omega_grid: np.ndarray, theta: np.ndarray, omega: np.ndarray):
    """Lower-corner indices and fractions of each (θ, θ̇) in the grid (θ periodic, θ̇ clamped)."""
    n_theta = theta_grid.size
    d_theta = 2 * np.pi / n_theta
    s = (np.mod(theta + np.pi, 2 * np.pi)) / d_theta
    i0 = np.floor(s).astype(np.int64)
    fi = s - i0
    i0 %= n_theta
    d_omega = omega_grid[1] - omega_grid[0]
    t = (np.clip(omega, omega_grid[0], omega_grid[-1]) - omega_grid[0]) / d_omega
    j0 = np.minimum(np.floor(t).astype(np.int64), omega_grid.size - 2)
    fj = t - j0
    return i0, (i0 + 1) % n_theta, fi, j0, fj


def _interpolate(values, theta_grid, omega_grid, theta, omega):
    i0, i1, fi, j0, fj = _cells(theta_grid, omega_grid, theta, omega)
    return ((1 - fi) * ((1 - fj) * values[i0, j0] + fj * values[i0, j0 + 1])
            + fi * ((1 - fj) * values[i1, j0] + fj * values[i1, j0 + 1]))


def optimal_value(*, n_theta: int = 301, n_omega: int = 301, omega_max: float = 3 * np.pi, n_actions: int = 9,
                  u_max: float = constants.MAX_TORQUE, dt: float = 1.0 / constants.CONTROL_RATE_HZ,
                  tau: float = DEFAULT_TAU, substeps: int = 4, tolerance: float = 1e-6,
                  evaluation_sweeps: int = 10, max_sweeps: int = 20000) -> OptimalValue:
    """V* of the swing-up task by value iteration (module docstring); stops when a greedy sweep
    changes no value by more than ``tolerance``. Raises ``RuntimeError`` if ``max_sweeps`` pass first."""
    for name, value, low in (("n_theta", n_theta, 8), ("n_omega", n_omega, 4), ("n_actions", n_actions, 2),
                             ("substeps", substeps, 1), ("evaluation_sweeps", evaluation_sweeps, 1)):
        if int(value) != value or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    for name, value in (("omega_max", omega_max), ("u_max", u_max), ("dt", dt), ("tau", tau), ("tolerance", tolerance)):
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    theta = -np.pi + 2 * np.pi * np.arange(n_theta) / n_theta
    omega = np.linspace(-omega_max, omega_max, n_omega)
    actions = np.linspace(-u_max, u_max, n_actions)
    gamma = float(np.exp(-dt / tau))
    T, W = np.meshgrid(theta, omega, indexing="ij")
    reward_here = np.cos(T).ravel()
    # Per action: where each grid state goes (its cell) and the step's discounted reward.
    cells, rewards = [], []
    for u in actions:
        t1, w1 = _step(T, W, float(u), dt, substeps)
        i0, i1, fi, j0, fj = _cells(theta, omega, t1.ravel(), w1.ravel())
        cells.append((i0 * n_omega + j0, i1 * n_omega + j0, fi, fj))
        rewards.append(0.5 * dt * (reward_here + gamma * np.cos(t1.ravel())))

    def backup(V_flat, a, rows=slice(None)):
        k00, k10, fi, fj = (c[rows] for c in cells[a])
        nxt = ((1 - fi) * ((1 - fj) * V_flat[k00] + fj * V_flat[k00 + 1])
               + fi * ((1 - fj) * V_flat[k10] + fj * V_flat[k10 + 1]))
        return rewards[a][rows] + gamma * nxt

    V = np.zeros(n_theta * n_omega)
    sweeps, residual = 0, np.inf
    while sweeps < max_sweeps:
        candidates = np.stack([backup(V, a) for a in range(n_actions)])
        greedy = np.argmax(candidates, axis=0)
        new = candidates[greedy, np.arange(V.size)]
        residual = float(np.max(np.abs(new - V)))
        V, sweeps = new, sweeps + 1
        if residual <= tolerance:
            break
        # The greedy policy's own backups (cheaper), then maximise again.
        groups = [np.flatnonzero(greedy == a) for a in range(n_actions)]
        for _ in range(evaluation_sweeps - 1):
            new = np.empty_like(V)
            for a, rows in enumerate(groups):
                if rows.size:
                    new[rows] = backup(V, a, rows)
            V, sweeps = new, sweeps + 1
    else:
        raise RuntimeError(f"value iteration did not reach tolerance {tolerance} in {max_sweeps} sweeps "
                           f"(last change {residual:.3g})")
    return OptimalValue(theta=theta, omega=omega, values=V.reshape(n_theta, n_omega), actions=actions, dt=dt, tau=tau,
                        substeps=substeps, sweeps=sweeps, residual=residual)


class GreedyPolicy(Policy):
    """The torque of ``value.actions`` maximising the one-step backup of V* from the current
    state: V*'s own greedy policy, acting on (θ, θ̇)."""

    def __init__(self, value: OptimalValue):
        self.value = value

    def reset(self) -> None:
        pass

    def q_values(self, state) -> np.ndarray:
        """The one-step backup of V* from ``state`` (θ, θ̇) for each of ``value.actions``."""
        v = self.value
        theta, omega = float(state[0]), float(state[1])
        t1, w1 = _step(np.full(v.actions.size, theta), np.full(v.actions.size, omega), v.actions, v.dt, v.substeps)
        return 0.5 * v.dt * (np.cos(theta) + v.gamma * np.cos(t1)) + v.gamma * _interpolate(v.values, v.theta, v.omega, t1, w1)

    def act(self, observation) -> np.ndarray:
        return np.array([self.value.actions[int(np.argmax(self.q_values(observation)))]])

    def observe(self, action) -> None:
        pass
