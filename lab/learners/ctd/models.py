"""Models of the dynamics ``f(x, u) = dx/dt`` for the CTD learner: what a model must offer
(:class:`DynamicsModel`) and :class:`RFWRModel`, the dynamics learned by RFWR (001 §2.1.1).

The value-gradient policy needs ``∂f/∂u``; DYNA's mental trials integrate ``predict`` by Euler
steps. The learned model is trained on forward differences ``(x_t − x_{t−Δt})/Δt`` (ours; the
references are silent), so such a step reproduces the sampled transitions. A system's true
equations, written with the same three methods, serve as a model that learns nothing.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from lab.angles import wrap_angle
from lab.learners.ctd.state import wrap_state
from lab.learners.rfwr import RFWR

__all__ = ["DynamicsModel", "RFWRModel"]


class DynamicsModel(Protocol):
    """What :class:`~lab.learners.ctd.agent.CTDAgent` needs of a model of ``f(x, u)``: its
    value ``(n,)``, its Jacobian in the action ``(n, m)`` and a learning step on the observed
    transition ``x_prev --u_prev--> x`` over ``dt`` seconds (a fixed model ignores it). A model
    that can be primed from demonstrations also has ``fit(states, actions, *, dt)``. A model
    that learns nothing and whose ∂f/∂u does not depend on ``(x, u)`` may say so with an
    attribute ``constant_jacobian_u`` ``(n, m)`` (what ``jacobian_u`` returns everywhere): the
    agent's compiled step then covers it."""

    def predict(self, x: np.ndarray, u: np.ndarray) -> np.ndarray: ...
    def jacobian_u(self, x: np.ndarray, u: np.ndarray) -> np.ndarray: ...
    def update(self, x_prev: np.ndarray, u_prev: np.ndarray, x: np.ndarray, *, dt: float) -> None: ...


class RFWRModel:
    """``f(θ, θ̇, u) → (θ̇, θ̈)`` learned by RFWR from forward differences of the wrapped
    state, ``((x_t ⊖ x_{t−Δt}) / Δt)`` at input ``(x_{t−Δt}, u_{t−Δt})``; ``∂f/∂u`` is the RFWR
    jacobian's last column. Defaults (ours): ``norm_in = (1, 3, 2.5)`` (θ, θ̇ and half of
    u_max) and ``init_D = 5``: the dynamics are smooth (sin θ, linear in θ̇ and u), and with
    RFWR's 25 the 3-D input space needs thousands of fields before any is trusted (after 3000
    random samples a test point still had none; with 5, 137 fields give θ̈ RMSE 0.24 rad/s²).
    """

    def __init__(self, *, norm_in: ArrayLike = (1.0, 3.0, 2.5), init_D: float | ArrayLike = 5.0,
                 **rfwr_kwargs: Any) -> None:
        self.rfwr_ = RFWR(3, 2, norm_in=norm_in, init_D=init_D, **rfwr_kwargs)
        self.speed_seen_ = 0.0  # the largest |θ̇| among the training inputs: where f has data
        self._next: tuple[tuple[bytes, int], np.ndarray] | None = None  # ∂f/∂u at the state after the last update

    def predict(self, x, u) -> np.ndarray:
        return self.rfwr_.predict(_input(x, u))

    def jacobian_u(self, x, u) -> np.ndarray:
        query = _input(x, u)
        if self._next is not None and self._next[0] == (query.tobytes(), self.rfwr_.n_updates_):
            return self._next[1]
        return self.rfwr_.predict_jacobian(query)[:, 2:]

    def update(self, x_prev, u_prev, x, *, dt) -> None:
        d = np.asarray(x, dtype=np.float64)[:2] - np.asarray(x_prev, dtype=np.float64)[:2]
        d[0] = wrap_angle(d[0])
        self.speed_seen_ = max(self.speed_seen_, abs(float(x_prev[1])), abs(float(x[1])))
        # The agent asks next for ∂f/∂u at (x, u_prev): computed in the same compiled call.
        query = _input(x, u_prev)
        _, J, _ = self.rfwr_.update_then_predict(_input(x_prev, u_prev), d / dt, query, jacobian=True)
        J = J[:, 2:]
        J.flags.writeable = False
        self._next = ((query.tobytes(), self.rfwr_.n_updates_), J)

    def fit(self, X: ArrayLike, U: ArrayLike, *, dt: float) -> RFWRModel:
        """Prime from one trajectory of states ``(T, 2)`` and executed actions ``(T, 1)``."""
        X, U = np.asarray(X, dtype=np.float64), np.asarray(U, dtype=np.float64).reshape(len(X), -1)
        for k in range(len(X) - 1):
            self.update(wrap_state(X[k]), U[k], wrap_state(X[k + 1]), dt=dt)
        return self


def _input(x, u) -> np.ndarray:
    """The model's input ``(θ, θ̇, u)``."""
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    return np.array([x[0], x[1], np.ravel(u)[0]], dtype=np.float64)
