"""The CTD learner's actor and its exploration: :class:`RFWRActor`, a policy regressed on the
value-gradient action ("we used the optimal action suggested by CTD to learn a model of the
policy (an actor)", 001 §2.1.1), so it can be primed from demonstrations; and
:class:`LowPassNoise`, low-pass filtered Gaussian noise, which the agent adds inside the
sigmoid as in Doya's ``u = u_max s(A(x) + σ n)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from lab.learners.ctd.state import wrap_state
from lab.learners.rfwr import RFWR

__all__ = ["LowPassNoise", "RFWRActor"]


class RFWRActor:
    """A policy ``(θ, θ̇) → u`` (torque units) represented by RFWR, regressed on the CTD
    value-gradient action (001 §2.1.1) or on demonstrated actions (priming). Torque units
    (rather than the sigmoid's argument) keep the regression targets bounded and make priming
    a plain regression on the demonstration. Default ``norm_in = (1, 3)`` (ours).

    Forgetting (ours): ``lambda_init = 0.99``, ``lambda_final = 0.999`` instead of RFWR's
    0.999 / 0.9999, because the actor chases a moving target (the value-gradient action of a
    critic that changes every trial): with RFWR's defaults each field averages ~10⁴ samples,
    about three 60 s trials. Measured (CTD with RFWR critic and model, actor acting, 60 s
    trials, seed 1; T_up in s): trials 6-10 gave 32.8, 32.0, 30.2, 13.9, 0.6 with RFWR's
    defaults and 35.0, 36.3, 35.4, 33.9, 35.6 with these; trials 21-27 averaged 41.5.
    """

    def __init__(self, *, norm_in: ArrayLike = (1.0, 3.0), init_D: float | ArrayLike = 25.0,
                 lambda_init: float = 0.99, lambda_final: float = 0.999, **rfwr_kwargs: Any) -> None:
        self.rfwr_ = RFWR(2, 1, norm_in=norm_in, init_D=init_D, lambda_init=lambda_init,
                          lambda_final=lambda_final, **rfwr_kwargs)
        self._next: tuple[tuple[bytes, int], float] | None = None  # the action at the last updated state

    def predict(self, x) -> float:
        x = np.asarray(x, dtype=np.float64)[:2]
        if self._next is not None and self._next[0] == (x.tobytes(), self.rfwr_.n_updates_):
            return self._next[1]
        return float(self.rfwr_.predict(x)[0])

    def update(self, x, u) -> None:
        # The agent asks next for the action at the same x: computed in the same compiled call.
        x = np.asarray(x, dtype=np.float64)[:2]
        y, _, _ = self.rfwr_.update_then_predict(x, np.ravel(u)[:1], x)
        self._next = ((x.tobytes(), self.rfwr_.n_updates_), float(y[0]))

    def fit(self, X: ArrayLike, U: ArrayLike) -> RFWRActor:
        """Prime from demonstrated states ``(T, 2)`` and actions ``(T, 1)``."""
        X = np.asarray(X, dtype=np.float64)
        U = np.asarray(U, dtype=np.float64).reshape(len(X), -1)
        for x, u in zip(X, U):
            self.update(wrap_state(x), u)
        return self


class LowPassNoise:
    """First-order low-pass filtered Gaussian noise (Doya 2000's exploration), exact
    discretisation of ``τ_n dn/dt = −n + ...`` with stationary standard deviation ``sigma``:
    ``n ← a n + σ √(1 − a²) ξ``, ``a = e^{−Δt/τ_n}``; starts at 0 each trial."""

    def __init__(self, sigma: float, tau_n: float, dt: float, rng: np.random.Generator) -> None:
        self.sigma, self.rng = float(sigma), rng
        self.a = float(np.exp(-dt / tau_n))
        self._innovation = self.sigma * float(np.sqrt(1.0 - self.a**2))
        self.n = 0.0

    def reset(self) -> None:
        self.n = 0.0

    def __call__(self) -> float:
        self.n = self.a * self.n + self._innovation * self.rng.standard_normal()
        return self.n

    def draws(self, k: int) -> np.ndarray:
        """The next ``k`` values, as ``k`` calls would give them (one draw of the generator)."""
        xi = self.rng.standard_normal(k).tolist()
        out = np.empty(k)
        n, a, innovation = self.n, self.a, self._innovation
        for i in range(k):
            n = a * n + innovation * xi[i]
            out[i] = n
        self.n = n
        return out
