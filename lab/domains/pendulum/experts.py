"""The pendulum's demonstrators: the balance LQR, and the swing-up teacher of 001 §2.1
(CasADi trajectory optimisation, tracked by time-varying LQR, caught at the top by the
balance LQR).

The plan is a direct multiple-shooting optimal control problem on Doya's pendulum
``m l^2 theta_ddot = -mu theta_dot + m g l sin(theta) + u`` (RK4 over each control interval),
minimising ``integral (1 - cos theta) + rho u^2`` subject to ``|u| <= u_max`` and ending at rest
upright. Energy pumping gives IPOPT its initial guess. In closed loop the teacher applies the
planned torque plus a time-varying LQR correction along the plan, and hands over to the
balance LQR once it is near the top; if the plan runs out first it keeps applying the last
planned torque with tracking about the plan's final (upright) state until the catch.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from lab.angles import wrap_angle
from lab.domains.pendulum import dynamics
from lab.domains.pendulum.constants import MAX_TORQUE
from lab.experts.lqr import LQRPolicy, lqr
from lab.policy import Policy

# The balance expert's weights are ours (the papers give none for the pendulum): a unit weight
# on the angle and a small one on the rate, with R chosen so that a 0.3 rad error asks for
# about the 5 N m the motor has (Bryson's rule, max acceptable angle 0.3 rad / torque 5 N m).
BALANCE_Q = (1.0 / 0.3**2, 0.1)
BALANCE_R = 1.0 / 5.0**2


def _balance_lqr(env):
    base = env.unwrapped
    A, B = base.linearize(np.zeros(2), np.zeros(1))
    return lqr(A, B, np.asarray(BALANCE_Q), BALANCE_R, discrete=True)


def balance_expert(env) -> LQRPolicy:
    """Discrete-time LQR about the upright, saturated at the torque limit."""
    env = env.unwrapped
    return LQRPolicy(_balance_lqr(env).K, action_low=env.action_space.low, action_high=env.action_space.high,
                     angle_index=[0])


@dataclass(frozen=True)
class SwingUpPlan:
    """Nominal states ``x[k] = (theta, theta_dot)`` at ``t[k] = k dt`` and torques ``u[k]``
    held over ``[t[k], t[k+1])``; ``K[k]`` are the tracking gains."""

    dt: float
    x: np.ndarray  # (N + 1, 2)
    u: np.ndarray  # (N,)
    K: np.ndarray  # (N, 1, 2)


def _pendulum_rhs(x, u):
    return ca.vertcat(x[1], dynamics.angular_acceleration(x[0], x[1], u, sin=ca.sin))


def _rk4_step(dt: float, substeps: int = 2) -> ca.Function:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    h, y = dt / substeps, x
    for _ in range(substeps):
        k1 = _pendulum_rhs(y, u)
        k2 = _pendulum_rhs(y + h / 2 * k1, u)
        k3 = _pendulum_rhs(y + h / 2 * k2, u)
        k4 = _pendulum_rhs(y + h * k3, u)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("step", [x, u], [y, ca.jacobian(y, x), ca.jacobian(y, u)])


def _energy_pumping_guess(x0: np.ndarray, N: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Bang-bang pumping ``u = u_max sign((E_top - E) theta_dot)``: an initial guess that swings up."""
    umax = MAX_TORQUE
    step = _rk4_step(dt)
    xs, us, x = [x0], [], x0
    e_top = dynamics.GRAVITY_TORQUE
    for _ in range(N):
        energy = dynamics.energy(x[0], x[1])
        direction = np.sign((e_top - energy) * x[1]) or 1.0
        u = umax * direction if abs(wrap_angle(x[0])) > 0.3 else 0.0
        x = np.asarray(step(x, u)[0]).ravel()
        xs.append(x)
        us.append(u)
    return np.array(xs), np.array(us)


def plan_swingup(x0, *, dt: float = 1 / 60, horizon: float = 5.0, torque_weight: float = 1e-3,
                 terminal_S: np.ndarray | None = None) -> SwingUpPlan:
    """Optimal swing-up from ``x0 = (theta, theta_dot)`` to rest upright within ``horizon`` s."""
    x0 = np.array(x0, dtype=np.float64)
    N = int(round(horizon / dt))
    step = _rk4_step(dt)
    x_guess, u_guess = _energy_pumping_guess(x0, N, dt)
    # The two uprights that bracket theta0 (2 pi k below and above it): ending at either never
    # passes over the top on the way. Solve for both and keep the cheaper plan.
    below = 2 * np.pi * np.floor(x0[0] / (2 * np.pi))
    best = None
    for target in (below, below + 2 * np.pi):
        guess = x_guess.copy()
        guess[:, 0] = np.clip(guess[:, 0], min(x0[0], target), max(x0[0], target))
        try:
            xs, us, cost = _solve(x0, target, N, dt, step, torque_weight, guess, u_guess)
        except RuntimeError:
            continue
        if best is None or cost < best[2]:
            best = (xs - np.array([target, 0.0]), us, cost)
    if best is None:
        raise RuntimeError(f"swing-up plan from {x0} did not converge towards either upright")
    xs, us, _ = best
    return SwingUpPlan(dt=dt, x=xs, u=us, K=_tracking_gains(xs, us, dt, step, terminal_S))


def _solve(x0, target, N, dt, step, torque_weight, x_guess, u_guess):
    umax = MAX_TORQUE
    opti = ca.Opti()
    X, U = opti.variable(2, N + 1), opti.variable(1, N)
    opti.subject_to(X[:, 0] == x0)
    for k in range(N):
        opti.subject_to(X[:, k + 1] == step(X[:, k], U[0, k])[0])
    opti.subject_to(opti.bounded(-umax, U, umax))
    opti.subject_to(X[0, N] == target)
    opti.subject_to(X[1, N] == 0)
    objective = dt * (ca.sum2(1 - ca.cos(X[0, :])) + torque_weight * ca.sumsqr(U))
    opti.minimize(objective)
    opti.set_initial(X, x_guess.T)
    opti.set_initial(U, u_guess[None, :])
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": 1000, "sb": "yes"})
    solution = opti.solve()  # RuntimeError if IPOPT fails
    return (np.asarray(solution.value(X)).T, np.atleast_1d(np.asarray(solution.value(U))).ravel(),
            float(solution.value(objective)))


# Tracking cost of the time-varying LQR (ours: angle errors matter most; torque is cheap
# relative to the 5 N m available).
TRACK_Q = np.diag([10.0, 1.0])
TRACK_R = np.array([[0.1]])


def _tracking_gains(xs, us, dt, step, terminal_S) -> np.ndarray:
    """Backward Riccati recursion along the plan (time-varying LQR)."""
    N = len(us)
    S = TRACK_Q if terminal_S is None else terminal_S
    gains = np.zeros((N, 1, 2))
    for k in reversed(range(N)):
        _, A, B = step(xs[k], us[k])
        A, B = np.asarray(A), np.asarray(B).reshape(2, 1)
        K = np.linalg.solve(TRACK_R + B.T @ S @ B, B.T @ S @ A)
        S = TRACK_Q + A.T @ S @ (A - B @ K)
        gains[k] = K
    return gains


class SwingUpTeacher(Policy):
    """Plans from the first observation of each episode, tracks the plan, then balances.

    Args:
        balance_K: gain of the balance LQR about the upright (from the MJCF linearisation).
        dt: control period (the env's).
        catch_angle, catch_rate: hand over to the balance LQR inside this box around upright.
        horizon: planning horizon in seconds.
    """

    def __init__(self, balance_K, *, dt: float, catch_angle: float = 0.3, catch_rate: float = 1.5,
                 horizon: float = 5.0, terminal_S=None):
        self.balance_K = np.atleast_2d(np.asarray(balance_K, dtype=np.float64))
        self.dt, self.catch_angle, self.catch_rate, self.horizon = dt, catch_angle, catch_rate, horizon
        self.terminal_S = terminal_S
        self.reset()  # usable without an explicit reset (cheap: no planning happens here)

    def reset(self) -> None:
        self.plan_: SwingUpPlan | None = None
        self._k = 0
        self.caught_ = False

    def act(self, observation) -> np.ndarray:
        x = np.array(observation, dtype=np.float64)
        x[0] = wrap_angle(x[0])
        umax = MAX_TORQUE
        if not self.caught_ and abs(x[0]) < self.catch_angle and abs(x[1]) < self.catch_rate:
            self.caught_ = True
        if self.caught_:
            return np.clip(-self.balance_K @ x, -umax, umax)
        if self.plan_ is None:
            self.plan_ = plan_swingup(x, dt=self.dt, horizon=self.horizon, terminal_S=self.terminal_S)
            self._k = 0
        k = min(self._k, len(self.plan_.u) - 1)
        self._k += 1
        error = x - self.plan_.x[k]
        error[0] = wrap_angle(error[0])
        return np.clip(self.plan_.u[k] - self.plan_.K[k] @ error, -umax, umax)


def swingup_teacher(env) -> SwingUpTeacher:
    """001's swing-up teacher for a pendulum env: CasADi plan + time-varying LQR tracking +
    the balance LQR catch (its gain from the MJCF linearisation)."""
    solution = _balance_lqr(env)
    return SwingUpTeacher(solution.K, dt=env.unwrapped.dt, terminal_S=solution.S)


# 001 §2.1: "a teacher provided us with 5 successful trials starting from different initial
# conditions". Which ones 001 does not say; ours: hanging at rest, hanging displaced by
# ±0.6 rad, hanging with a push of 1.5 rad/s, and a displaced start moving the other way.
DEMONSTRATION_STARTS = ((np.pi, 0.0), (np.pi - 0.6, 0.0), (np.pi + 0.6, 0.0), (np.pi, 1.5), (np.pi + 1.2, -1.0))
DEMONSTRATION_SECONDS = 10.0  # ours: the swing-up takes < 6 s; the rest shows the teacher balancing


def swingup_demonstrations(env, *, seconds: float = DEMONSTRATION_SECONDS, starts=DEMONSTRATION_STARTS,
                           seed: int = 0):
    """001's five teacher demonstrations: one closed-loop run of the swing-up teacher from each
    start in the pendulum ``env``, recorded at the env's rate as ``(θ, θ̇) -> τ``."""
    from lab.rollout import demonstrations_from, rollout

    teacher = swingup_teacher(env)
    steps = int(round(seconds * env.unwrapped.config.control_rate_hz))
    trajectories = [rollout(env, teacher, steps=steps, seed=seed + i, options={"state": list(start)}, name=f"teacher-{i}")
                    for i, start in enumerate(starts)]
    return demonstrations_from(env, trajectories, source="expert:casadi-swingup")
