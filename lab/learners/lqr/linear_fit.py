"""Linear regressions from a demonstration (001 §2.2): the policy ``K_demo`` and the model
``f_demo = [A B]``.

Both refuse data that cannot determine them (fewer rows than unknowns, or no excitation in
some direction) with a message that says so, and warn when the fit is ill-conditioned.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from lab.data import Demonstrations, Trajectory

# Above this condition number of the regressors the estimate is dominated by noise in the
# weakly excited directions; 1e8 leaves ~8 of float64's 16 digits.
ILL_CONDITIONED = 1e8


class IllConditionedWarning(UserWarning):
    """A regression's regressors are nearly collinear; its estimate is unreliable."""


@dataclass(frozen=True)
class LinearFit:
    """``Y ~ X @ coef``: the coefficients, the regressors' condition number, the residual RMS,
    the rows used, and ``X^T X`` (so a recursive estimator can continue from here)."""

    coef: np.ndarray
    condition_number: float
    residual_rms: np.ndarray
    n_rows: int
    gram: np.ndarray


def least_squares(X: np.ndarray, Y: np.ndarray, *, what: str, names: tuple[str, ...] = ()) -> LinearFit:
    """Ordinary least squares with checks that name the problem instead of a LinAlgError."""
    X = np.asarray(X, dtype=np.float64)
    Y = np.asarray(Y, dtype=np.float64).reshape(len(X), -1)
    n_rows, n_cols = X.shape
    if n_rows < n_cols:
        raise ValueError(f"{what}: {n_rows} samples cannot determine {n_cols} unknowns per output; "
                         f"the demonstration is too short (need at least {n_cols} rows)")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise ValueError(f"{what}: the data contain NaN or inf")
    singular = np.linalg.svd(X, compute_uv=False)
    if singular[-1] <= singular[0] * np.finfo(float).eps * max(X.shape):
        _, _, Vt = np.linalg.svd(X)
        direction = Vt[-1]
        label = ", ".join(f"{w:+.2f} {n}" for w, n in zip(direction, names)) if names else \
            ", ".join(f"{w:+.3f}" for w in direction)
        raise ValueError(f"{what}: the regressors are rank-deficient (rank {int(np.sum(singular > singular[0] * 1e-12))} "
                         f"of {n_cols}); the demonstration never excites the direction [{label}]")
    condition = float(singular[0] / singular[-1])
    if condition > ILL_CONDITIONED:
        warnings.warn(f"{what}: regressors are ill-conditioned (condition number {condition:.3g} > "
                      f"{ILL_CONDITIONED:.0e}); the estimate is unreliable", IllConditionedWarning, stacklevel=3)
    coef, *_ = np.linalg.lstsq(X, Y, rcond=None)
    residual = Y - X @ coef
    return LinearFit(coef, condition, np.sqrt(np.mean(residual**2, axis=0)), n_rows, X.T @ X)


def _trajectories(demos: Demonstrations | Trajectory | list[Trajectory]) -> list[Trajectory]:
    if isinstance(demos, Trajectory):
        return [demos]
    return list(demos)


def fit_linear_policy(demos, *, observation_names: tuple[str, ...] = ()) -> tuple[np.ndarray, LinearFit]:
    """``K_demo`` with ``u = -K_demo x``: regress the actions on the observed states (no offset:
    the task's equilibrium is the origin)."""
    trajs = _trajectories(demos)
    X = np.concatenate([t.observations for t in trajs])
    U = np.concatenate([t.actions for t in trajs])
    names = observation_names or tuple(getattr(demos, "observation_names", ()))
    fit = least_squares(X, U, what="K_demo (actions on states)", names=names)
    return -fit.coef.T, fit


def fit_linear_model(demos, *, observation_names: tuple[str, ...] = ()) -> tuple[np.ndarray, np.ndarray, LinearFit]:
    """``f_demo = [A B]``: regress each state ``x_t`` on the previous state and command
    ``(x_{t-1}, u_{t-1})``, within each trajectory."""
    trajs = _trajectories(demos)
    X = np.concatenate([np.hstack([t.observations[:-1], t.actions[:-1]]) for t in trajs])
    Y = np.concatenate([t.observations[1:] for t in trajs])
    n = trajs[0].observations.shape[1]
    obs = observation_names or tuple(getattr(demos, "observation_names", ()))
    acts = tuple(getattr(demos, "action_names", ()))
    fit = least_squares(X, Y, what="f_demo (next state on state and command)", names=obs + acts if obs else ())
    AB = fit.coef.T
    return AB[:, :n], AB[:, n:], fit
