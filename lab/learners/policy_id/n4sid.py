"""Dynamic linear policies by subspace identification (000 §2; Van Overschee & De Moor 1996).

The policy is the dual of a dynamical system: the environment's observations are its
*inputs* ``o`` and the actions its *outputs* ``a``, in innovation form

    z_{t+1} = A z_t + B o_t + K e_t,        a_t = C z_t + D o_t + e_t,

with ``e_t`` the part of the action the history cannot predict (covariance ``Re``). As a
policy it runs the steady-state Kalman predictor: ``act(o_t)`` returns ``C z_t + D o_t``,
``observe(a_t)`` forms ``e_t = a_t - C z_t - D o_t`` from the executed action and steps
``z_{t+1} = A z_t + B o_t + K e_t``.

The system is identified by :mod:`lab.learners.policy_id.subspace` with the observations as
inputs and the actions as outputs: ``method="pbsid"`` (predictor-based, consistent under
closed loop, which is the LfD case: the environment's observations respond to past actions)
or ``method="n4sid"`` (combined deterministic-stochastic N4SID, which assumes open-loop
data). The order is given, chosen by Bauer's singular-value criterion (``order="auto"``) or
by time-blocked cross-validation (``order="cv"``). By default the subspace estimate is then
refined by the prediction-error method (``refine=True``;
:func:`~lab.learners.policy_id.subspace.refine_prediction_error`), as system identification
toolboxes do after a subspace fit: the subspace estimate is consistent but not efficient, the
prediction-error minimum is the Gaussian maximum-likelihood one, and it predicts held-out
actions better (``tests/test_n4sid.py``; ``lab bench``'s n4sid entry reports the held-out
error with and without it).

Data are centred and scaled per channel before identification; the fitted matrices ``A_``
to ``K_`` are in the data's units (centred coordinates), so Markov parameters and transfer
functions compare directly with a true controller's.
"""

from __future__ import annotations

import warnings
from typing import Any, ClassVar

import numpy as np

from lab.learners.policy_id.policies import (
    AUTO,
    PolicyLearner,
    Segment,
    Standardizer,
    check_choice,
    check_positive,
)
from lab.learners.policy_id.subspace import IdentificationWarning, markov_parameters, n4sid, pbsid, refine_prediction_error

__all__ = ["N4SIDPolicy"]


class N4SIDPolicy(PolicyLearner):
    """A linear dynamic policy identified by subspace methods; runs as a Kalman predictor.

    Args:
        order: state dimension, "auto" (singular-value criterion) or "cv" (time-blocked
            cross-validation over ``1..max_order``).
        horizon: block rows of the Hankel matrices (N4SID: past = future = horizon; PBSID:
            the VARX past window and the future window), or "auto" (cross-validation).
        method: "pbsid" (closed-loop consistent, the default for demonstrations) or "n4sid".
        weighting: N4SID's SVD weighting, "cva", "moesp" or "n4sid" (PBSID ignores it).
        feedthrough: estimate ``D`` (the action reacts to the current observation).
        max_order: the largest order "auto" and "cv" consider.
        refine: refine the subspace estimate by the prediction-error method (not with
            relabelled targets, whose errors are not the predictor's own).
    """

    auto_grids: ClassVar[dict[str, tuple[Any, ...]]] = {"horizon": (5, 10, 15, 20)}

    def __init__(self, order: int | str = AUTO, *, horizon: int | str = 10, method: str = "pbsid",
                 weighting: str = "cva", feedthrough: bool = True, max_order: int = 10, refine: bool = True) -> None:
        self.order = order
        self.horizon = horizon
        self.method = method
        self.weighting = weighting
        self.feedthrough = feedthrough
        self.max_order = max_order
        self.refine = refine

    def _check_params(self) -> None:
        if not (isinstance(self.order, str) and self.order in (AUTO, "cv")):
            check_positive(self.order, "order", integer=True)
        check_positive(self.horizon, "horizon", integer=True, allow_auto=True)
        check_choice(self.method, "method", ("pbsid", "n4sid"))
        check_choice(self.weighting, "weighting", ("cva", "moesp", "n4sid"))
        for name in ("feedthrough", "refine"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
        check_positive(self.max_order, "max_order", integer=True)

    def _cv_grids(self) -> dict[str, tuple[Any, ...]]:
        grids = super()._cv_grids()
        if self.order == "cv":
            grids["order"] = tuple(range(1, int(self.max_order) + 1))
        return grids

    def min_length_for(self, params: dict[str, Any]) -> int:
        h = int(params["horizon"])
        return 2 * h + 1 if params["method"] == "n4sid" else h + 2

    def memory_for(self, params: dict[str, Any]) -> int:
        return int(params["horizon"]) * (2 if params["method"] == "n4sid" else 1)

    def _length_reason(self, params: dict[str, Any]) -> str:
        return f"method={params['method']!r}, horizon={params['horizon']}"

    def _fit(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        obs = np.concatenate([s.observations for s in sequences])
        act = np.concatenate([s.actions for s in sequences])
        # Data without variation leave the subspace matrices rank-deficient (LAPACK fails deep
        # inside): say what is missing instead.
        flat = np.flatnonzero(np.ptp(act, axis=0) == 0)
        if flat.size:
            raise ValueError(f"actions[:, {flat[0]}] is constant ({act[0, flat[0]]:g}) over all the data: there is no "
                             "policy dynamics to identify")
        if np.all(np.ptp(obs, axis=0) == 0):
            raise ValueError("the observations are constant over all the data: the input does not excite the policy")
        horizon, n_actions = int(params["horizon"]), act.shape[1]
        limit = (horizon - 1) * n_actions if params["method"] == "n4sid" else horizon * n_actions
        if not isinstance(self.order, str) and self.order > limit:
            raise ValueError(f"order={self.order} is more than {params['method']} with horizon={horizon} and "
                             f"{n_actions} action(s) can identify (at most {limit}); lengthen the horizon or lower "
                             "the order")
        self.observation_scaler_, self.action_scaler_ = Standardizer(obs), Standardizer(act)
        us = [self.observation_scaler_(s.observations) for s in sequences]
        ys = [self.action_scaler_(s.actions) for s in sequences]
        labelled = any(s.targets is not s.actions and not np.array_equal(s.targets, s.actions) for s in sequences)
        order = params["order"]
        if params["method"] == "n4sid":
            if labelled:
                raise ValueError(
                    "targets that differ from the executed actions need method='pbsid' (N4SID's "
                    "Hankel matrices use one output sequence for past and future)"
                )
            model = n4sid(us, ys, int(params["horizon"]), order, weighting=params["weighting"],
                          feedthrough=params["feedthrough"], max_order=int(params["max_order"]))
        else:
            # Targets keep their own mean (they may be offset from the executed actions).
            target_mean = np.concatenate([s.targets for s in sequences]).mean(axis=0)
            targets = [(s.targets - target_mean) / self.action_scaler_.scale for s in sequences] if labelled else None
            model = pbsid(us, ys, int(params["horizon"]), order, feedthrough=params["feedthrough"],
                          max_order=int(params["max_order"]), targets=targets)
        if params["refine"] and not labelled:
            # The predictor starts each sequence from z = 0, whose errors over the first
            # `horizon` steps are the start-up, not the model: left out, they stop the refinement
            # trading the steady state for the transient (tests/test_n4sid.py, open loop).
            model = refine_prediction_error(model, us, ys, feedthrough=params["feedthrough"],
                                            skip=int(params["horizon"]))
        # Back to data units: o = so * u + mo, a = sa * y + ma.
        so, sa = self.observation_scaler_.scale, self.action_scaler_.scale
        self.A_ = model.A
        self.B_ = model.B / so[None, :]
        self.C_ = sa[:, None] * model.C
        self.D_ = sa[:, None] * model.D / so[None, :]
        self.K_ = model.K / sa[None, :]
        self.Re_ = sa[:, None] * model.Re * sa[None, :]
        self.observation_mean_ = self.observation_scaler_.mean
        self.action_mean_ = self.action_scaler_.mean
        self.target_mean_ = target_mean if params["method"] == "pbsid" and labelled else self.action_mean_
        self.order_ = model.order
        if not isinstance(self.order, str) and model.order < self.order:
            warnings.warn(f"order={self.order} was asked for, but the data's subspace has rank {model.order}: "
                          f"fitted order {model.order}", IdentificationWarning, stacklevel=4)
        self.singular_values_ = model.singular_values
        self.correlations_ = model.correlations
        self.eigenvalues_ = np.linalg.eigvals(self.A_)
        self.predictor_A_ = self.A_ - self.K_ @ self.C_
        radius = float(np.max(np.abs(np.linalg.eigvals(self.predictor_A_))))
        self.predictor_radius_ = radius
        if radius >= 1.0:
            warnings.warn(
                f"identified predictor A - K C has spectral radius {radius:.3f} >= 1; the policy's "
                "filter will diverge (try another order or horizon)", IdentificationWarning, stacklevel=4,
            )

    # ------------------------------------------------------------------ analysis
    def markov_parameters(self, count: int = 20) -> np.ndarray:
        """Impulse response from observations to actions, ``(count, da, do)``: ``D, CB, CAB, ...``."""
        self._require_fitted()
        return markov_parameters(self.A_, self.B_, self.C_, self.D_, count)

    def transfer_function(self, z: complex | np.ndarray) -> np.ndarray:
        """``D + C (z I - A)^{-1} B`` at each complex ``z``: ``(len(z), da, do)``."""
        self._require_fitted()
        zs = np.atleast_1d(np.asarray(z, dtype=complex))
        n = self.A_.shape[0]
        return np.stack([self.D_ + self.C_ @ np.linalg.solve(zk * np.eye(n) - self.A_, self.B_) for zk in zs])

    def to_statespace(self, dt: float | bool = True):
        """The deterministic part ``(A, B, C, D)`` as a ``control.StateSpace`` (centred units)."""
        import control

        self._require_fitted()
        return control.ss(self.A_, self.B_, self.C_, self.D_, dt)

    # ------------------------------------------------------------------ filtering
    def _reset(self) -> None:
        self.state_ = np.zeros(self.A_.shape[0])
        self._pending: np.ndarray | None = None
        self._pending_prediction: np.ndarray | None = None

    def _act(self, observation: np.ndarray) -> np.ndarray:
        o = observation - self.observation_mean_
        prediction = self.C_ @ self.state_ + self.D_ @ o
        self._pending, self._pending_prediction = o, prediction
        return prediction + self.target_mean_

    def _observe(self, action: np.ndarray) -> None:
        if self._pending is None:
            raise ValueError("observe(action) was called without a preceding act(observation)")
        innovation = (action - self.action_mean_) - self._pending_prediction
        self.state_ = self.A_ @ self.state_ + self.B_ @ self._pending + self.K_ @ innovation
        self._pending = self._pending_prediction = None

    def predict_sequence(self, seq: Segment) -> np.ndarray:
        # The predictor as one linear recursion: z' = (A - K C) z + (B - K D) o + K a.
        self._reset()
        O = seq.observations - self.observation_mean_
        Acts = seq.actions - self.action_mean_
        Ab = self.predictor_A_
        drive = O @ (self.B_ - self.K_ @ self.D_).T + Acts @ self.K_.T
        z = self.state_
        out = np.empty_like(Acts)
        C, D = self.C_, self.D_
        for k in range(seq.T):
            out[k] = C @ z + D @ O[k]
            z = Ab @ z + drive[k]
        self.state_ = z
        return out + self.target_mean_
