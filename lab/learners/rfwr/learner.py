"""The RFWR estimator: its hyperparameters and their checks, the learning API (``update``,
``update_batch``, handed to an update engine), the learned state, prediction with confidence
and Jacobian, and ``save``/``load`` (done by :mod:`lab.learners.rfwr.persistence`)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from lab.learners.rfwr import compiled, kernels, persistence, reference
from lab.learners.rfwr import engine as vectorized
from lab.learners.rfwr.constants import ENGINES, PREDICT_CHUNK, SAMPLE_BOUND, W_ACTIVE
from lab.learners.rfwr.layout import Fields
from lab.learners.rfwr.settings import Settings
from lab.learners.rfwr.validation import finite_matrix, finite_vector, float_array, positive_int

__all__ = ["RFWR"]


class RFWR:
    """Receptive field weighted regression, learned one sample at a time.

    Parameters (defaults from ``../shared/REFERENCES.md`` unless marked *ours*):
        n_in, n_out: input and output dimensions.
        norm_in: per-dimension input scale (scalar or ``(n_in,)``); the learner works on
            ``x / norm_in``, so ``init_D`` is in normalised units. Set it to the inputs'
            standard deviation (or a comparable scale): we read the references' "normalised"
            as unit variance, the scale at which their ``init_D`` works on their cross
            function. Default 1 (*ours*: no data is seen before the first update).
        init_D: initial distance metric, a scalar (times I), an ``(n_in,)`` diagonal or an
            ``(n_in, n_in)`` symmetric positive-definite matrix. Default 25 (REFERENCES: 25·I
            on normalised inputs). Err on the narrow side: a field wider than the feature it
            sits on can find a lower LOO cost by widening further (averaging in flat
            surroundings) than by narrowing, and then never narrows.
        w_gen: a field is added at x when no field has ``w > w_gen``. Default 0.2
            (REFERENCES: 0.1–0.2; the upper end gives the denser coverage).
        w_prune: when two fields both have ``w > w_prune`` the narrower (larger det D) is
            removed. Default 0.9 (REFERENCES: 0.9–1.0; 1.0 disables pruning).
        penalty: γ of the ``(γ/n_in) Σ D_ij²`` term that keeps fields from shrinking without
            bound, in squared output units (J's units). Default 1e-7 (REFERENCES: 1e-7–1e-4;
            in our tests with outputs of order 1, 1e-5 and above already widened every field
            against the data, so we take the low end).
        init_alpha: learning rate of M, scalar or ``(n_in, n_in)``. Default 250
            (REFERENCES: 50–250; the per-sample gradient scales as 1/W, so D learning slows as
            fields fill and the upper end is none too fast).
        meta: meta-learn the rates (IDBD-style on log α). Default False (REFERENCES: optional).
        meta_rate: step of the log-rate update. Default 250 (*ours*: the references give no
            value; larger values speed D learning up but can also drive rates to zero).
        lambda_init, lambda_final, tau_lambda: forgetting factor of each field, starting at
            ``lambda_init`` and moving per update of the field as ``λ ← τ λ + λ_final (1 − τ)``.
            Defaults 0.999 → 0.9999 (REFERENCES); τ = 0.99 (*ours*: the references give none;
            λ then reaches ``lambda_final`` within a few hundred updates of the field).
        diag_only: learn a diagonal D only. Default False.
        update_D: learn D at all (False freezes every field at its initial D). Default True.
        kernel: ``"gaussian"`` ``exp(-q/2)`` or ``"bisquare"`` ``(1 - q/4)²`` for q < 4, with
            ``q = (x − c)ᵀ D (x − c)``. Default ``"gaussian"`` (REFERENCES).
        seed: seed of the generator ``update_batch(..., shuffle=True)`` draws its orders from
            (``rng_``). Nothing else is random.

    Learned state: ``n_fields``, ``centers_``, ``metrics_`` (D in input units),
    ``trustworthy_``, ``n_updates_``. An empty model predicts 0 with infinite uncertainty.

    What the engines work on, each an attribute: ``settings`` (:class:`Settings`: the checked
    hyperparameters and their derived constants, fixed at construction; the constructor's
    arguments stay attributes as given, for ``get_params``), ``fields``
    (:class:`~lab.learners.rfwr.layout.Fields`: the packed rows and counts) and ``rng_``;
    ``engine`` selects the implementation. Compiled code outside the model (the CTD agent's
    steps) learns in ``kernel_state()`` and reports back with ``record_compiled_updates``.
    """

    PARAM_NAMES: ClassVar[tuple[str, ...]] = (
        "n_in", "n_out", "norm_in", "init_D", "w_gen", "w_prune", "penalty", "init_alpha", "meta",
        "meta_rate", "lambda_init", "lambda_final", "tau_lambda", "diag_only", "update_D", "kernel", "seed",
    )  # fmt: skip

    def __init__(
        self,
        n_in: int,
        n_out: int = 1,
        *,
        norm_in: float | ArrayLike = 1.0,
        init_D: float | ArrayLike = 25.0,
        w_gen: float = 0.2,
        w_prune: float = 0.9,
        penalty: float = 1e-7,
        init_alpha: float | ArrayLike = 250.0,
        meta: bool = False,
        meta_rate: float = 250.0,
        lambda_init: float = 0.999,
        lambda_final: float = 0.9999,
        tau_lambda: float = 0.99,
        diag_only: bool = False,
        update_D: bool = True,
        kernel: str = "gaussian",
        seed: int | None = 0,
    ) -> None:
        self.n_in = positive_int(n_in, "n_in")
        self.n_out = positive_int(n_out, "n_out")
        self.norm_in = norm_in
        self.init_D = init_D
        self.w_gen = w_gen
        self.w_prune = w_prune
        self.penalty = penalty
        self.init_alpha = init_alpha
        self.meta = meta
        self.meta_rate = meta_rate
        self.lambda_init = lambda_init
        self.lambda_final = lambda_final
        self.tau_lambda = tau_lambda
        self.diag_only = diag_only
        self.update_D = update_D
        self.kernel = kernel
        self.seed = seed
        params = self.get_params()
        del params["seed"]
        self.settings = Settings.from_params(**params)  # what the engines read, checked and derived once
        if seed is not None and not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
            raise ValueError(f"seed must be an int or None, got {seed!r}")
        self._engine = "compiled"
        self.fields = Fields.empty(self.settings.layout.width)
        self.rng_ = np.random.default_rng(seed)

    # ------------------------------------------------------------------ hyperparameters

    def get_params(self) -> dict[str, Any]:
        """The constructor arguments, as given."""
        return {name: getattr(self, name) for name in self.PARAM_NAMES}

    @property
    def engine(self) -> str:
        """The update and prediction engine: ``"compiled"`` (numba, the default),
        ``"vectorized"`` (NumPy over the active fields: the engine before the compiled one, kept
        as the benchmarks' baseline) or ``"reference"`` (the per-field loop: the oracle of the
        tests). The same equations; the numbers differ in the last bits between engines."""
        return self._engine

    @engine.setter
    def engine(self, name: str) -> None:
        if name not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {name!r}")
        self._engine = name

    # ------------------------------------------------------------------ learned state

    @property
    def n_fields(self) -> int:
        """Number of receptive fields."""
        return self.fields.count

    @property
    def n_updates_(self) -> int:
        """Number of samples learned so far."""
        return self.fields.n_updates

    @property
    def centers_(self) -> np.ndarray:
        """Field centres in input units, ``(n_fields, n_in)``, read-only copy."""
        return _readonly(self._field("c") * self.settings.norm)

    @property
    def metrics_(self) -> np.ndarray:
        """Distance metrics D in input units, ``(n_fields, n_in, n_in)``, read-only copy:
        ``w = K((x − c)ᵀ D (x − c))`` with x and c in input units."""
        scale = 1.0 / self.settings.norm
        return _readonly(self._field("D") * scale[:, None] * scale[None, :])

    @property
    def trustworthy_(self) -> np.ndarray:
        """Which fields take part in predictions, ``(n_fields,)`` bool, read-only copy."""
        return _readonly(self._field("trust") > 0.5)

    def _field(self, name: str) -> np.ndarray:
        lay, K = self.settings.layout, self.fields.count
        return self.fields.rows[:K, lay.slices[name]].reshape((K, *lay.shapes[name])).copy()

    def kernel_state(self, room: int = 0) -> np.ndarray:
        """The packed rows (``fields.rows``) as the compiled kernels need them: with room for
        ``room`` more fields, and the fields' activation boxes (columns ``box``, which the
        kernels use to skip fields that cannot be active) current. The compiled kernels keep the
        boxes; the NumPy engines and a load do not, and mark them stale. A caller whose compiled
        kernels learn in these rows reports the result with :meth:`record_compiled_updates`."""
        fields = self.fields
        if room:
            fields.grow(room)
        if fields.boxes_stale:
            compiled.refresh_boxes(fields.rows, fields.count, self.settings.packed[0])
            fields.boxes_stale = False
        return fields.rows

    def record_compiled_updates(self, count: int, n_updates: int) -> None:
        """After compiled kernels outside this object (the CTD agent's steps) learned in the
        rows :meth:`kernel_state` returned, in place: the number of fields they left and the
        number of samples learned in all (``n_updates_`` from then on)."""
        self.fields.count, self.fields.n_updates = int(count), int(n_updates)

    # ------------------------------------------------------------------ learning

    def update(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Learn one sample; returns the prediction at ``x`` made before learning it, ``(n_out,)``.

        Raises:
            ValueError: if ``x`` is not ``(n_in,)`` or ``y`` not ``(n_out,)`` (a scalar when
                ``n_out == 1``), or either holds NaN/inf or a value beyond ±``SAMPLE_BOUND``
                (1e30: its squares in the sufficient statistics would overflow); the model is
                then unchanged.
        """
        x = finite_vector(x, "x", self.n_in, bound=SAMPLE_BOUND)
        y = finite_vector(y, "y", self.n_out, bound=SAMPLE_BOUND)
        return self._step(x / self.settings.norm, y)

    def update_then_predict(self, x: ArrayLike, y: ArrayLike, x_query: ArrayLike, *,
                            jacobian: bool = False) -> tuple[np.ndarray, np.ndarray, bool]:
        """``update(x, y)``, then ``predict_with_jacobian(x_query)`` (the Jacobian only when
        ``jacobian``, else zeros) in the updated model: one compiled call for a learner that
        learns a transition and then asks at the next state. Returns ``(ŷ, ∂ŷ/∂x, active)``
        at ``x_query``; the same checks as ``update`` and ``predict``."""
        x = finite_vector(x, "x", self.n_in, bound=SAMPLE_BOUND)
        y = finite_vector(y, "y", self.n_out, bound=SAMPLE_BOUND)
        x_query = finite_vector(x_query, "x_query", self.n_in)
        if self._engine != "compiled":
            self._step(x / self.settings.norm, y)
            return self._point(x_query, jacobian=jacobian)
        n, m = self.n_in, self.n_out
        out = np.empty(m + m * n + 1)
        fields = self.fields
        fields.count = compiled.step_then_point(self.kernel_state(room=1), fields.count, x / self.settings.norm, y,
                                                *self.settings.packed, np.empty(m), x_query, out, jacobian)
        fields.n_updates += 1
        return out[:m], out[m : m + m * n].reshape(m, n), bool(out[-1])

    def update_batch(self, X: ArrayLike, Y: ArrayLike, *, shuffle: bool = False) -> np.ndarray:
        """Learn the rows of ``X`` ``(N, n_in)`` and ``Y`` ``(N, n_out)`` (or ``(N,)`` when
        ``n_out == 1``) one at a time, in order or, with ``shuffle``, in an order drawn from the
        model's seeded generator. Returns, aligned with the rows of ``X``, the prediction made
        for each row just before it was learned, ``(N, n_out)``.

        Raises:
            ValueError: on wrong shapes or NaN/inf anywhere (the row and column are named);
                nothing is learned then.
        """
        X = finite_matrix(X, "X", self.n_in, bound=SAMPLE_BOUND)
        Y = finite_matrix(Y, "Y", self.n_out, allow_1d=self.n_out == 1, bound=SAMPLE_BOUND)
        if X.shape[0] != Y.shape[0]:
            raise ValueError(f"X has {X.shape[0]} rows but Y has {Y.shape[0]}")
        order = self.rng_.permutation(X.shape[0]) if shuffle else np.arange(X.shape[0])
        Xn = X / self.settings.norm
        preds = np.zeros((X.shape[0], self.n_out))
        if self._engine == "compiled":  # the rows in one compiled loop (the same steps in the same order)
            Y = np.ascontiguousarray(Y)
            fields = self.fields
            done = 0
            while done < len(order):
                S = self.kernel_state(room=1)
                fields.count, done_now = compiled.step_rows(S, fields.count, Xn, Y, order, done,
                                                            *self.settings.packed, preds)
                fields.n_updates += done_now - done
                done = done_now
            return preds
        for i in order:
            preds[i] = self._step(Xn[i], Y[i])
        return preds

    def _step(self, xn: np.ndarray, y: np.ndarray) -> np.ndarray:
        fields = self.fields
        if self._engine == "compiled":
            pred = np.empty(self.n_out)
            fields.count = compiled.step(self.kernel_state(room=1), fields.count, xn, y, *self.settings.packed, pred)
        else:
            update = reference.step if self._engine == "reference" else vectorized.step
            pred = update(self.settings, fields, xn, y)
            fields.boxes_stale = True
        fields.n_updates += 1
        return pred

    # ------------------------------------------------------------------ prediction

    def predict(
        self, X: ArrayLike, *, return_confidence: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Predictions for ``X`` ``(N, n_in)`` → ``(N, n_out)`` (or ``(n_in,)`` → ``(n_out,)``).

        The prediction is Σ w_k ŷ_k / Σ w_k over the trustworthy fields with w_k > 0.001, and 0
        where there are none. With ``return_confidence`` also the predictive standard
        deviation, ``sqrt(Σ w_k [s_k² (1 + ℓ_k(x)) + (ŷ_k − ŷ)²] / Σ w_k)``, where s_k² is the
        field's weighted mean squared leave-one-out error and ℓ_k(x) its leverage at x (the
        mixture of the fields' predictive distributions); ``inf`` where no field is active.
        """
        X, single = self._predict_input(X)
        if single and not return_confidence and self._engine == "compiled":
            return self._point(X[0], jacobian=False)[0]
        Y, std, _, _ = self._evaluate(X, confidence=return_confidence, jacobian=False)
        if single:
            Y, std = Y[0], std[0] if std is not None else None
        return (Y, std) if return_confidence else Y

    def predict_jacobian(self, x: ArrayLike) -> np.ndarray:
        """∂ŷ/∂x in input units: ``(n_in,)`` → ``(n_out, n_in)``, ``(N, n_in)`` → ``(N, n_out, n_in)``.

        Exact derivative of ``predict`` (the fields' weights included), except across the
        0.001 activation cut, where ``predict`` steps by at most 0.001 of a field's share.
        """
        X, single = self._predict_input(x)
        if single and self._engine == "compiled":
            return self._point(X[0], jacobian=True)[1]
        _, _, J, _ = self._evaluate(X, confidence=False, jacobian=True)
        return J[0] if single else J

    def predict_with_jacobian(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray, bool]:
        """``(predict(x), predict_jacobian(x), active)`` for one input ``(n_in,)`` in a single
        pass; ``active`` says whether any trustworthy field is active at ``x`` (where none is,
        the prediction is 0 by convention, not by fit)."""
        X, _ = self._predict_input(np.asarray(x).reshape(-1))
        if self._engine == "compiled":
            return self._point(X[0], jacobian=True)
        Y, _, J, active = self._evaluate(X, confidence=False, jacobian=True)
        return Y[0], J[0], bool(active[0])

    def _point(self, x: np.ndarray, *, jacobian: bool) -> tuple[np.ndarray, np.ndarray, bool]:
        """``(ŷ, ∂ŷ/∂x, active)`` at one checked input, by the compiled single-point kernel (the
        per-step path of an agent: one call, no temporaries beyond the result)."""
        n, m = self.n_in, self.n_out
        if self._engine != "compiled":
            Y, _, J, active = self._evaluate(x[None, :], confidence=False, jacobian=jacobian)
            return Y[0], (J[0] if jacobian else np.zeros((m, n))), bool(active[0])
        out = np.empty(m + m * n + 1)
        if self.fields.count:
            compiled.evaluate_point(self.kernel_state(), self.fields.count, x, *self.settings.packed, out, jacobian)
        else:
            out[:] = 0.0
        return out[:m], out[m : m + m * n].reshape(m, n), bool(out[-1])

    def _predict_input(self, X: ArrayLike) -> tuple[np.ndarray, bool]:
        if type(X) is np.ndarray and X.ndim == 1:
            return finite_vector(X, "x", self.n_in)[None, :], True
        arr = float_array(X, "X")
        if arr.ndim == 1:
            return finite_vector(arr, "x", self.n_in)[None, :], True
        return finite_matrix(arr, "X", self.n_in), False

    def _evaluate(self, X: np.ndarray, *, confidence: bool, jacobian: bool):
        N, n, m = X.shape[0], self.n_in, self.n_out
        Y = np.zeros((N, m))
        std = np.full((N, m), np.inf) if confidence else None
        J = np.zeros((N, m, n)) if jacobian else None
        active = np.zeros(N, dtype=bool)
        s, K = self.settings, self.fields.count
        if K == 0:
            return Y, std, J, active
        if self._engine == "compiled":
            compiled.evaluate(self.kernel_state(), K, np.ascontiguousarray(X / s.norm), s.packed[0], s.norm,
                              Y, std if confidence else Y, J if jacobian else _NO_JACOBIAN, active, confidence,
                              jacobian)
            return Y, std, J, active
        S = self.fields.rows
        trusted = np.flatnonzero(S[:K, s.layout.col["trust"]] == 1.0)
        if trusted.size == 0:
            return Y, std, J, active
        f = s.layout.views(S[trusted])
        Xn = X / s.norm
        chunk = max(1, PREDICT_CHUNK // trusted.size)
        for start in range(0, N, chunk):
            sl = slice(start, min(N, start + chunk))
            xn = Xn[sl]
            d = xn[:, None, :] - f.c[None]
            Md = np.einsum("kij,pkj->pki", f.M, d)
            w = kernels.weight(s.kernel, np.einsum("pki,pki->pk", Md, Md))
            w = np.where(w > W_ACTIVE, w, 0.0)
            sw = w.sum(axis=1)
            has = sw > 0
            active[sl] = has
            safe = np.where(has, sw, 1.0)
            dx = xn[:, None, :] - f.mean[None]
            y_k = f.b0[None] + np.einsum("pki,kim->pkm", dx, f.beta)
            y = np.einsum("pk,pkm->pm", w, y_k) / safe[:, None]
            Y[sl] = y
            if confidence:
                WJ = np.where(f.WJ > 0, f.WJ, 1.0)
                s2 = f.E / WJ[:, None]
                lev = 1.0 / f.W[None] + np.einsum("pki,kij,pkj->pk", dx, f.P, dx)
                dev = y_k - y[:, None, :]
                var = np.einsum("pk,pkm->pm", w, s2[None] * (1.0 + lev)[:, :, None] + dev * dev) / safe[:, None]
                std[sl] = np.where(has[:, None], np.sqrt(np.maximum(var, 0.0)), np.inf)
            if jacobian:
                dwdq, _ = kernels.derivatives(s.kernel, w)
                # ∂w/∂x = dw/dq · 2 Mᵀ M (x − c); w = 0 below the cut, so its derivative is 0 too.
                dwdx = 2.0 * dwdq[:, :, None] * np.einsum("kji,pkj->pki", f.M, Md)
                dev = y_k - y[:, None, :]
                Jn = np.einsum("pk,kim->pmi", w, f.beta) + np.einsum("pkm,pki->pmi", dev, dwdx)
                J[sl] = Jn / safe[:, None, None] / s.norm[None, None, :]
        return Y, std, J, active


    # ------------------------------------------------------------------ persistence

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the model (hyperparameters, fields, generator state) to ``path`` as ``.npz``
        (exactly that name; written atomically; no pickle). ``load`` restores it exactly."""
        return persistence.save(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RFWR:
        """Read a model written by ``save``.

        Raises:
            ValueError: naming ``path`` if the file is missing, unreadable, of another format or
                holds inconsistent or non-finite state.
        """
        return persistence.load(cls, path)

    def __repr__(self) -> str:
        return f"RFWR(n_in={self.n_in}, n_out={self.n_out}, n_fields={self.fields.count})"


_NO_JACOBIAN = np.zeros((0, 0, 0))  # what the compiled evaluate is handed when no Jacobian is asked for


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a
