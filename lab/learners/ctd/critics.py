"""CTD critics: value functions learned from the continuous-time TD error (Doya 2000;
``../shared/REFERENCES.md``, "CTD").

- value ``V(x(t)) = ∫_t^∞ e^{−(s−t)/τ} r(x(s)) ds``; TD error ``δ = r − V/τ + dV/dt``, in
  Euler form ``δ ≈ r + [(1 − Δt/τ) V(x_t) − V(x_{t−Δt})] / Δt`` (:func:`td_error`);
- a critic linear in its parameters learns with eligibility traces ``de/dt = −e/κ + ∂V/∂w``,
  ``dw/dt = η δ e``, integrated by Euler steps of Δt (:class:`LinearCritic`, e.g. on
  :class:`PeriodicRBF` features; the discrete equivalents are ``γ = 1 − Δt/τ``,
  ``λ = (1 − Δt/κ)/(1 − Δt/τ)``);
- RFWR has no parameter gradient, so :class:`RFWRCritic` applies the TD target as a supervised
  sample: ``V(x_{t−Δt}) ← V(x_{t−Δt}) + Δt δ = Δt r + (1 − Δt/τ) V(x_t)``, the way Schaal and
  Atkeson trained RFWR value functions (001 §2.1.1: "The V-function ... incrementally learned
  by ... RFWR").

- :class:`FieldTDCritic` keeps RFWR's representation (receptive fields placed where no field is
  active, each a local linear model) but learns it as :class:`LinearCritic` learns: by Doya's
  CTD with eligibility traces on the fields' offsets and slopes, a step by the TD error instead
  of RFWR's recursive least squares towards a target (issue 38, item 2's first variant).

The agent hands its critic the wrapped state of :mod:`lab.learners.ctd.state`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from lab.angles import wrap_angle
from lab.learners.rfwr import RFWR

__all__ = ["Critic", "FieldTDCritic", "LinearCritic", "PeriodicRBF", "RFWRCritic", "td_error"]


def td_error(r: float, v_prev: float, v: float, dt: float, tau: float) -> float:
    """Euler form of Doya's TD error: ``r + [(1 − Δt/τ) V(x_t) − V(x_{t−Δt})] / Δt``."""
    return float(r + ((1.0 - dt / tau) * v - v_prev) / dt)


class Critic(Protocol):
    """What :class:`~lab.learners.ctd.agent.CTDAgent` needs of a critic. A critic may also
    have ``covers(x)`` (whether it represents V at x; the agent's actor learns only there) and
    ``end_trial()`` (called when a trial closes)."""

    def value(self, x: np.ndarray) -> float: ...
    def gradient(self, x: np.ndarray) -> np.ndarray: ...
    def reset(self) -> None: ...
    def update(self, x_prev: np.ndarray, r: float, x: np.ndarray, *, dt: float, tau: float, kappa: float) -> float: ...


class LinearCritic:
    """``V(x) = wᵀ φ(x)`` learned by CTD with eligibility traces (Doya 2000; see the module).

    ``features(x)`` returns ``(φ (p,), ∂φ/∂x (p, n))``. Per step ``x_{t−Δt} → x_t``, Euler
    integration of the continuous-time equations:
    ``e ← e + Δt (−e/κ + φ(x_{t−Δt}))`` (the gradient of the value being corrected enters the
    trace before the update, as in TD(λ)), ``w ← w + Δt η δ e``. The effective per-step rate on
    a single state is about ``η κ Δt`` times ``Δt δ``-sized errors, i.e. a TD(λ) step of ``η κ``.

    Args:
        features: the feature map (see above), e.g. :class:`PeriodicRBF`.
        n_features: p.
        eta: learning rate η (1/s). Default 1.0 (ours: REFERENCES gives no value; with
            normalised features of total weight 1, η κ = 0.1 is a stable TD step).
        w0: initial weights (default zeros).
    """

    def __init__(self, features: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], n_features: int,
                 *, eta: float = 1.0, w0: ArrayLike | None = None) -> None:
        self.features = features
        self.n_features = int(n_features)
        self.eta = float(eta)
        self.w_ = np.zeros(self.n_features) if w0 is None else np.array(w0, dtype=np.float64).reshape(self.n_features)
        self.e_ = np.zeros(self.n_features)
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def _features(self, x) -> tuple[np.ndarray, np.ndarray]:
        """``features(x)``, remembered for the last two states: an agent's step asks for the
        features of x_{t−Δt} and x_t in the update and of x_t again for the gradient, and the
        next step for x_t again (``features`` must be a function of x alone, as PeriodicRBF is)."""
        x = np.asarray(x, dtype=np.float64)
        key = x.tobytes()
        hit = self._cache.get(key)
        if hit is None:
            hit = self.features(x)
            if len(self._cache) >= 2:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = hit
        return hit

    def value(self, x) -> float:
        return float(self.w_ @ self._features(x)[0])

    def gradient(self, x) -> np.ndarray:
        return self.w_ @ self._features(x)[1]

    def reset(self) -> None:
        """Clear the eligibility traces (the weights are kept)."""
        self.e_ = np.zeros(self.n_features)

    def update(self, x_prev, r, x, *, dt, tau, kappa) -> float:
        phi_prev = self._features(x_prev)[0]
        phi = self._features(x)[0]
        delta = td_error(r, float(self.w_ @ phi_prev), float(self.w_ @ phi), dt, tau)
        self.e_ += dt * (-self.e_ / kappa + phi_prev)
        self.w_ += dt * self.eta * delta * self.e_
        return delta


class PeriodicRBF:
    """Normalised Gaussian basis on a grid over ``(θ, θ̇)`` with angle distances taken modulo
    2π (Doya 2000 used a normalised Gaussian network on a grid for the pendulum; the grid
    sizes here are ours). Callable: ``x -> (φ (p,), ∂φ/∂x (p, 2))``; ``n_features = p``.
    """

    def __init__(self, n_theta: int = 15, n_omega: int = 15, omega_max: float = 5.0 * np.pi / 4.0) -> None:
        th = -np.pi + 2.0 * np.pi * np.arange(n_theta) / n_theta
        om = np.linspace(-omega_max, omega_max, n_omega)
        T, O = np.meshgrid(th, om, indexing="ij")
        self.centers = np.column_stack([T.ravel(), O.ravel()])
        self.widths = np.array([2.0 * np.pi / n_theta, 2.0 * omega_max / max(n_omega - 1, 1)])
        self.n_features = self.centers.shape[0]

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = np.asarray(x, dtype=np.float64)[None, :2] - self.centers
        d[:, 0] = wrap_angle(d[:, 0])
        z = d / self.widths
        q = 0.5 * np.sum(z * z, axis=1)
        # Shifted by the smallest exponent (φ and ∂φ/∂x are unchanged by a common factor): far
        # off the grid every exp(−q) underflows to 0, and φ would be 0/0.
        a = np.exp(q.min() - q)
        s = a.sum()
        phi = a / s
        da = -a[:, None] * z / self.widths  # ∂a_i/∂x
        dphi = (da - phi[:, None] * da.sum(axis=0)[None, :]) / s
        return phi, dphi


class RFWRCritic:
    """V(x) represented by RFWR, trained by supervised samples of a TD target.

    ``target="lambda_return"`` (default): the trial's states are fitted, at the end of the trial,
    to their λ-returns ``G_t = Δt r_t + γ((1 − λ) V(x_{t+1}) + λ G_{t+1})`` with Doya's
    ``γ = 1 − Δt/τ`` and ``λ = (1 − Δt/κ)/(1 − Δt/τ)``, bootstrapped from V at the last state:
    the forward view of the eligibility trace, which a learner without a parameter gradient can
    use. Measured on the pendulum (true model, value-gradient policy, 20 s trials, seed 1): time
    up rises from 0 to ~9-12 s of 20 s within 20 trials with κ = 0.1 s, and to ~15 s within 7
    trials with κ = 1 s; the per-step ``target="td"`` below did not learn in 25 trials.

    ``target="td"``: each step, ``V(x_{t−Δt}) ← V(x_{t−Δt}) + Δt δ`` (TD(0) as a supervised
    sample).

    Eligibility: RFWR has no weight vector to carry a trace, so a trace is realised (when
    ``trace_steps > 0``) as a queue of the last ``trace_steps`` states before ``x_{t−Δt}``;
    the k-th older one is updated towards ``V(x_j) + (1 − Δt/κ)^k Δt δ`` (the decay of Doya's
    trace). Default ``trace_steps = 0`` (omitted), our choice: each queued state costs one more
    RFWR update per step (≈ 0.15 ms here), and because RFWR's local RLS averages targets over
    its memory rather than stepping by the error, a decayed increment on an old state is a
    much weaker (and state-density dependent) version of the trace it stands for.
    Measured on a 40-state path with constant r = −0.5 (true V = −0.5), 20 passes: without
    the queue V reached only −0.03 (each pass moves an RLS-averaged target by ~Δt δ, so the
    supervised critic learns slowly); with ``trace_steps = 3`` it went from −0.03 at the start
    to −0.97 at the end of the path, i.e. it overshoots; treat the queue as experimental.

    Values are clipped to ``value_bounds`` wherever they are used (in δ and in the target).
    Default ``(−1, 1)``: with ``|r| ≤ 1`` (cos θ) and τ = 1 s, ``|V| ≤ τ max|r| = 1`` holds for
    every policy. Ours, and needed: without it the bootstrapped targets, read off RFWR's
    local linear models a step beyond the data they were fitted on, diverged to |V| ~ 10⁴
    within one 20 s trial on the pendulum. Set it to ``τ × (r_min, r_max)`` for other rewards.

    Args:
        n_in: state dimension (2 for the pendulum).
        trace_steps: length of the state queue (0 disables it).
        value_bounds: ``(low, high)`` or None (no clipping).
        replay_trials, replay_passes: the λ-return fit's memory (trials, the last one included)
            and its passes over it, each with the targets recomputed (``end_trial``). Default 1
            and 1: one fit of the trial just ended.
        norm_in, init_D, **rfwr_kwargs: passed to :class:`~lab.learners.rfwr.RFWR`. Default
            ``norm_in = (1, 3)`` (ours: ~the spread of θ and of θ̇ during a swing).
    """

    def __init__(self, n_in: int = 2, *, target: str = "lambda_return", trace_steps: int = 0,
                 value_bounds: tuple[float, float] | None = (-1.0, 1.0),
                 norm_in: ArrayLike = (1.0, 3.0), init_D: float | ArrayLike = 25.0, seed: int = 0,
                 replay_trials: int = 1, replay_passes: int = 1, **rfwr_kwargs: Any) -> None:
        if target not in ("td", "lambda_return"):
            raise ValueError(f"target must be 'td' or 'lambda_return', got {target!r}")
        if trace_steps < 0:
            raise ValueError(f"trace_steps must be >= 0, got {trace_steps}")
        for name, count in (("replay_trials", replay_trials), ("replay_passes", replay_passes)):
            if isinstance(count, bool) or not isinstance(count, int) or count < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {count!r}")
        self.replay_trials, self.replay_passes = replay_trials, replay_passes
        self._replay: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=replay_trials)
        self.target = target
        self._constants: tuple[float, float, float] | None = None
        if value_bounds is not None and not value_bounds[0] < value_bounds[1]:
            raise ValueError(f"value_bounds must be (low, high) with low < high, got {value_bounds}")
        self.trace_steps = int(trace_steps)
        self.value_bounds = value_bounds
        self.rfwr_ = RFWR(n_in, 1, norm_in=norm_in, init_D=init_D, seed=seed, **rfwr_kwargs)
        self._trial: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # chunks of (X_prev, r, X) of the trial
        self._queue: deque[np.ndarray] = deque(maxlen=max(self.trace_steps, 1))
        self._cache: dict[tuple[bytes, int], tuple[float, np.ndarray, bool]] = {}

    def _evaluate(self, x) -> tuple[float, np.ndarray, bool]:
        """``(V(x) clipped, ∂V/∂x, covered)`` in one RFWR pass, remembered for the last two
        states (an agent asks for V, its gradient and its coverage at x, and for V at x again
        as the next step's x_{t−Δt}) for as long as the RFWR has not been updated."""
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        key = (x.tobytes(), self.rfwr_.n_updates_)  # any update of the RFWR, from anywhere, misses
        hit = self._cache.get(key)
        if hit is None:
            y, J, active = self.rfwr_.predict_with_jacobian(x)
            v = float(y[0])
            if self.value_bounds is not None:
                v = min(max(v, self.value_bounds[0]), self.value_bounds[1])
            if len(self._cache) >= 2:
                self._cache.pop(next(iter(self._cache)))
            J[0].flags.writeable = False  # handed out repeatedly
            self._cache[key] = hit = (v, J[0], active)
        return hit

    def value(self, x) -> float:
        return self._evaluate(x)[0]

    def gradient(self, x) -> np.ndarray:
        return self._evaluate(x)[1]

    def covers(self, x) -> bool:
        """Whether a trusted receptive field is active at ``x`` (elsewhere RFWR predicts 0 and
        its gradient says nothing about the task)."""
        return self._evaluate(x)[2]

    def reset(self) -> None:
        self._queue.clear()
        self._trial.clear()

    def end_trial(self) -> None:
        """With ``target="lambda_return"``: fit V to the trial's λ-returns (see the class doc).
        With ``replay_trials`` > 1 the last that many trials (real and mental) are kept, and
        with ``replay_passes`` > 1 their λ-returns are recomputed with the current V and fitted
        again that many times (issue 38's replayed λ-returns: a target that follows V as it is
        learned, where one fit per trial leaves RFWR's averaged target behind)."""
        if self.target != "lambda_return" or not self._trial:
            self._trial.clear()
            return
        self._replay.append(tuple(np.concatenate(parts) for parts in zip(*self._trial)))
        self._trial.clear()
        for _ in range(self.replay_passes):
            fits = [self._lambda_returns(X, rewards, X_next) for X, rewards, X_next in self._replay]
            self.rfwr_.update_batch(np.concatenate([X for X, _ in fits]), np.concatenate([g for _, g in fits])[:, None],
                                    shuffle=True)

    def _lambda_returns(self, X: np.ndarray, rewards: np.ndarray, X_next: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(X, G)``: a trial's states and their λ-returns under the current V."""
        dt, tau, kappa = self._constants
        gamma = 1.0 - dt / tau
        lam = (1.0 - dt / kappa) / (1.0 - dt / tau)  # REFERENCES: the discrete trace decay
        v_next = self.rfwr_.predict(X_next)[:, 0]
        if self.value_bounds is not None:
            v_next = np.clip(v_next, *self.value_bounds)
        returns = np.empty(len(rewards))
        following = v_next[-1]  # bootstrap from V at the trial's last state
        for t in range(len(rewards) - 1, -1, -1):
            following = dt * rewards[t] + gamma * ((1.0 - lam) * v_next[t] + lam * following)
            returns[t] = following
        if self.value_bounds is not None:
            returns = np.clip(returns, *self.value_bounds)
        return X, returns

    def record(self, X_prev: np.ndarray, rewards: np.ndarray, X: np.ndarray, *, dt: float, tau: float,
               kappa: float) -> None:
        """Keep transitions ``X_prev (k, n) --r (k,)--> X (k, n)`` of the running trial for the
        end-of-trial fit (``target="lambda_return"``; what ``update`` does for one, without
        computing δ: for a caller that has it already, e.g. the compiled agent step)."""
        self._trial.append((np.array(X_prev, dtype=np.float64), np.array(rewards, dtype=np.float64),
                            np.array(X, dtype=np.float64)))
        self._constants = (dt, tau, kappa)

    def update(self, x_prev, r, x, *, dt, tau, kappa) -> float:
        x_prev = np.asarray(x_prev, dtype=np.float64)
        v_prev, v = self.value(x_prev), self.value(x)
        delta = td_error(r, v_prev, v, dt, tau)
        if self.target == "lambda_return":
            self.record(x_prev[None], [float(r)], np.asarray(x, dtype=np.float64)[None], dt=dt, tau=tau, kappa=kappa)
            return delta
        self.rfwr_.update(x_prev, [v_prev + dt * delta])
        if self.trace_steps:
            decay = 1.0 - dt / kappa
            for k, xj in enumerate(reversed(self._queue), start=1):
                self.rfwr_.update(xj, [self.value(xj) + decay**k * dt * delta])
            self._queue.append(x_prev.copy())
        return delta


class FieldTDCritic:
    """``V(x) = Σ_k w̄_k(x) (b_k + β_kᵀ z_k)``, ``z_k = (x − c_k) / norm_in``, ``w̄`` the fields'
    normalised Gaussian weights ``w_k = exp(−z_kᵀ D z_k / 2)``: RFWR's local linear models
    (a field is added at a visited state where no field has ``w > w_gen``, with RFWR's initial
    metric ``D = init_D``, kept), learned by Doya's CTD with eligibility traces on every
    field's ``(b, β)`` exactly as :class:`LinearCritic` learns its weights (the features being
    ``w̄_k`` and ``w̄_k z_k``): ``e ← e + Δt (−e/κ + ∂V/∂θ(x_{t−Δt}))``, ``θ ← θ + Δt η δ e``.

    Issue 38's first candidate for an RFWR critic that learns as the RBF critic does: RFWR's
    local RLS averages its targets over its memory, so a target that moves as V is learned
    moves it by little; a gradient step moves it by η Δt δ every step. A new field starts at
    ``b = V(x)`` (so adding it leaves V where it was) and ``β = 0``. ``δ`` and V are read with
    values clipped to ``value_bounds`` (as :class:`RFWRCritic`). Weights below RFWR's activity
    threshold (1e-3) count as 0.

    Args:
        n_in: state dimension.
        eta: learning rate η (1/s); default 5, the RBF critic's (``RBF_CRITIC_ETA``).
        norm_in, init_D, w_gen: as :class:`~lab.learners.rfwr.RFWR`'s (defaults: the RFWR
            critic's ``norm_in = (1, 3)``, RFWR's ``init_D = 25`` and ``w_gen = 0.2``).
        max_fields: a bound on the number of fields (an error beyond it: a sign of a state
            that runs away, not of a value function that needs them).
        value_bounds: ``(low, high)`` or None.
    """

    def __init__(self, n_in: int = 2, *, eta: float = 5.0, norm_in: ArrayLike = (1.0, 3.0),
                 init_D: float = 25.0, w_gen: float = 0.2, max_fields: int = 5000,
                 value_bounds: tuple[float, float] | None = (-1.0, 1.0)) -> None:
        self.n_in = int(n_in)
        self.eta = float(eta)
        self.norm_in = np.broadcast_to(np.asarray(norm_in, dtype=np.float64), (self.n_in,)).copy()
        self.init_D = float(init_D)
        self.w_gen = float(w_gen)
        self.max_fields = int(max_fields)
        if value_bounds is not None and not value_bounds[0] < value_bounds[1]:
            raise ValueError(f"value_bounds must be (low, high) with low < high, got {value_bounds}")
        self.value_bounds = value_bounds
        self.centers_ = np.zeros((0, self.n_in))
        self.params_ = np.zeros((0, 1 + self.n_in))  # per field: b, then β
        self.e_ = np.zeros_like(self.params_)

    @property
    def n_fields(self) -> int:
        return int(self.centers_.shape[0])

    def _weights(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(w (K,), z (K, n))`` at ``x``, w cut below RFWR's activity threshold."""
        z = (x[None, :] - self.centers_) / self.norm_in
        w = np.exp(-0.5 * self.init_D * np.sum(z * z, axis=1))
        return np.where(w > 1e-3, w, 0.0), z

    def _features(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(φ (K, 1 + n), w, z)``: ``φ_k = w̄_k [1, z_k]`` (0 where no field is active)."""
        w, z = self._weights(x)
        total = w.sum()
        bar = w / total if total > 0 else w
        return bar[:, None] * np.column_stack([np.ones(len(w)), z]), w, z

    def _clip(self, v: float) -> float:
        return v if self.value_bounds is None else min(max(v, self.value_bounds[0]), self.value_bounds[1])

    def value(self, x) -> float:
        phi, _, _ = self._features(np.asarray(x, dtype=np.float64).reshape(-1))
        return self._clip(float(np.sum(phi * self.params_)))

    def gradient(self, x) -> np.ndarray:
        """∂V/∂x of the unclipped V (the policy's ascent direction)."""
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        w, z = self._weights(x)
        total = w.sum()
        if total <= 0:
            return np.zeros(self.n_in)
        b, beta = self.params_[:, 0], self.params_[:, 1:]
        local = b + np.sum(beta * z, axis=1)  # each field's prediction
        dw = -(w * self.init_D)[:, None] * z / self.norm_in  # ∂w_k/∂x
        bar = w / total
        value = float(bar @ local)
        # V = Σ w_k y_k / Σ w_k: ∂V/∂x = Σ [∂w_k (y_k − V) + w_k ∂y_k] / Σ w
        return (local - value) @ dw / total + bar @ (beta / self.norm_in)

    def covers(self, x) -> bool:
        return bool(self._weights(np.asarray(x, dtype=np.float64).reshape(-1))[0].sum() > 0)

    def reset(self) -> None:
        """Clear the eligibility traces (the fields and their parameters are kept)."""
        self.e_ = np.zeros_like(self.params_)

    def _add_field(self, x: np.ndarray) -> None:
        if self.n_fields >= self.max_fields:
            raise RuntimeError(f"FieldTDCritic: more than max_fields = {self.max_fields} fields; the states run away")
        v = self.value(x)
        self.centers_ = np.vstack([self.centers_, x[None, :]])
        self.params_ = np.vstack([self.params_, np.r_[v, np.zeros(self.n_in)][None, :]])
        self.e_ = np.vstack([self.e_, np.zeros((1, 1 + self.n_in))])

    def update(self, x_prev, r, x, *, dt, tau, kappa) -> float:
        x_prev = np.asarray(x_prev, dtype=np.float64).reshape(-1)
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        if self.n_fields == 0 or self._weights(x_prev)[0].max() <= self.w_gen:
            self._add_field(x_prev)
        phi_prev, _, _ = self._features(x_prev)
        delta = td_error(r, self._clip(float(np.sum(phi_prev * self.params_))), self.value(x), dt, tau)
        self.e_ += dt * (-self.e_ / kappa + phi_prev)
        self.params_ += dt * self.eta * delta * self.e_
        return delta