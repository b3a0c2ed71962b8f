"""What the update engines and the prediction of an RFWR read besides its fields: the checked
hyperparameters and the constants derived from them once (:class:`Settings`, made by
:meth:`Settings.from_params` from an :class:`~lab.learners.rfwr.RFWR`'s constructor arguments)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lab.learners.rfwr import compiled
from lab.learners.rfwr.constants import KERNELS, LEARN_FACTOR, STATS_FACTOR
from lab.learners.rfwr.layout import Layout
from lab.learners.rfwr.validation import check_nonneg, check_open_unit, float_array

__all__ = ["Settings"]


@dataclass(frozen=True, eq=False)
class Settings:
    """An RFWR's hyperparameters as its engines use them (normalised-input units), and what is
    derived from them. Made once per model; the engines take it explicitly with the fields.

    ``norm`` is ``norm_in`` as an ``(n_in,)`` array, ``M_init`` the upper-triangular factor of
    ``init_D`` (``D = MᵀM``), ``loga_init`` the log of ``init_alpha`` as ``(n_in, n_in)``; the
    rest keep the constructor's names and values. Derived (not arguments): ``mask`` (the
    metric's learned entries, ``mask_flat`` raveled), ``layout`` (the packed row), the weights
    from which a field's LOO statistics (``stats_from``) and its metric learning
    (``learn_from``) start, ``lam_step = lambda_final (1 − tau_lambda)``, and ``packed``, the
    compiled kernels' ``(ints, floats, consts)`` (:func:`lab.learners.rfwr.compiled.pack`).
    """

    n_in: int
    n_out: int
    norm: np.ndarray
    M_init: np.ndarray
    loga_init: np.ndarray
    w_gen: float
    w_prune: float
    penalty: float
    meta: bool
    meta_rate: float
    lambda_init: float
    lambda_final: float
    tau_lambda: float
    diag_only: bool
    update_D: bool
    kernel: str
    mask: np.ndarray = field(init=False)
    mask_flat: np.ndarray = field(init=False)
    layout: Layout = field(init=False)
    stats_from: float = field(init=False)
    lam_step: float = field(init=False)
    learn_from: float = field(init=False)
    packed: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False)

    def __post_init__(self) -> None:
        n = self.n_in
        derive = object.__setattr__  # frozen: the derived fields are set once, here
        mask = np.eye(n) if self.diag_only else np.triu(np.ones((n, n)))
        derive(self, "mask", mask)
        derive(self, "mask_flat", mask.ravel())
        derive(self, "layout", Layout(n, self.n_out))
        derive(self, "stats_from", STATS_FACTOR * (n + 1))
        derive(self, "lam_step", self.lambda_final * (1.0 - self.tau_lambda))
        derive(self, "learn_from", LEARN_FACTOR * (n + 1))
        derive(self, "packed", compiled.pack(self))

    @classmethod
    def from_params(cls, n_in: int, n_out: int, *, norm_in: Any, init_D: Any, w_gen: Any, w_prune: Any,
                    penalty: Any, init_alpha: Any, meta: Any, meta_rate: Any, lambda_init: Any, lambda_final: Any,
                    tau_lambda: Any, diag_only: Any, update_D: Any, kernel: Any) -> Settings:
        """Check an RFWR's constructor arguments (``n_in`` and ``n_out`` already positive ints)
        and derive its settings; a ``ValueError`` names the first bad argument."""
        n = n_in
        norm = float_array(norm_in, "norm_in")
        if norm.ndim == 0:
            norm = np.full(n, float(norm))
        if norm.shape != (n,) or not np.all(np.isfinite(norm)) or np.any(norm <= 0):
            raise ValueError(f"norm_in must be a positive finite scalar or shape ({n},), got {norm_in!r}")

        D = float_array(init_D, "init_D")
        if D.ndim == 0:
            D = np.eye(n) * float(D)
        elif D.shape == (n,):
            D = np.diag(D)
        if D.shape != (n, n) or not np.all(np.isfinite(D)):
            raise ValueError(
                f"init_D must be a finite scalar, shape ({n},) or ({n}, {n}), got shape {np.shape(init_D)}"
            )
        if not np.allclose(D, D.T, rtol=1e-12, atol=0.0):
            raise ValueError("init_D must be symmetric")
        try:
            L = np.linalg.cholesky(D)
        except np.linalg.LinAlgError:
            raise ValueError("init_D must be positive definite") from None
        if diag_only and np.any(D[~np.eye(n, dtype=bool)] != 0):
            raise ValueError("init_D must be diagonal when diag_only=True")
        M_init = np.triu(L.T)

        alpha = float_array(init_alpha, "init_alpha")
        if alpha.ndim == 0:
            alpha = np.full((n, n), float(alpha))
        if alpha.shape != (n, n) or not np.all(np.isfinite(alpha)) or np.any(alpha <= 0):
            raise ValueError(
                f"init_alpha must be a positive finite scalar or shape ({n}, {n}), got {init_alpha!r}"
            )
        loga_init = np.log(alpha)

        check_open_unit(w_gen, "w_gen", upper_closed=False)
        check_open_unit(w_prune, "w_prune", upper_closed=True)
        if not w_prune > w_gen:
            raise ValueError(f"w_prune ({w_prune}) must exceed w_gen ({w_gen})")
        check_nonneg(penalty, "penalty")
        check_nonneg(meta_rate, "meta_rate")
        check_open_unit(lambda_init, "lambda_init", upper_closed=True)
        check_open_unit(lambda_final, "lambda_final", upper_closed=True)
        check_nonneg(tau_lambda, "tau_lambda")
        if tau_lambda > 1:
            raise ValueError(f"tau_lambda must be in [0, 1], got {tau_lambda!r}")
        for name, value in (("meta", meta), ("diag_only", diag_only), ("update_D", update_D)):
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f"{name} must be a bool, got {value!r}")
        if kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
        return cls(n_in=n, n_out=n_out, norm=norm, M_init=M_init, loga_init=loga_init, w_gen=w_gen, w_prune=w_prune,
                   penalty=penalty, meta=meta, meta_rate=meta_rate, lambda_init=lambda_init,
                   lambda_final=lambda_final, tau_lambda=tau_lambda, diag_only=diag_only, update_D=update_D,
                   kernel=kernel)
