"""Receptive Field Weighted Regression (RFWR; Schaal & Atkeson 1996, 1998).

An incremental, local learner: a set of receptive fields, each a Gaussian (or bisquare) kernel
``w = K((x - c)ᵀ D (x - c))`` around a fixed centre ``c`` with its own linear model fitted by
weighted recursive least squares (RLS) with forgetting, and its own distance metric
``D = MᵀM`` (``M`` upper triangular) learned by stochastic gradient descent on a penalised
leave-one-out (LOO) cost. Fields are added where no field is active enough (``w_gen``) and
removed where two overlap too much (``w_prune``). The prediction is the activation-weighted
mean of the trustworthy fields' linear models::

    model = RFWR(2, norm_in=X.std(axis=0))
    y_before = model.update(x, y)            # one sample; or model.update_batch(X, Y)
    Y = model.predict(X_test)                # (N, n_out); return_confidence=True adds a std
    J = model.predict_jacobian(x)            # (n_out, n_in), dŷ/dx
    model.save("v.npz"); model = RFWR.load("v.npz")

Equations (``../shared/REFERENCES.md``; derivations in the comments). Inputs are scaled
first, ``x ← x / norm_in``. For one sample, per active field (``w > 0.001``):

- forgetting means: ``W ← λW + w``, ``mean_x ← mean_x + (w/W)(x − mean_x)``, same for ``b0``
  from ``y``;
- weighted RLS on the centred sample (``P`` starts at 1e10·I), with ``e_cv = y − ŷ_k(x)``
  before the update: ``P ← (P − P x̃ x̃ᵀ P / (λ/w + x̃ᵀ P x̃)) / λ``, ``β ← β + w P x̃ e_cvᵀ``;
- distance metric: ``M ← M − α ∂J/∂M`` with
  ``J = (1/W) Σ w ‖e_cv‖² / (1 − h)² + (γ/n) Σ D_ij²`` through the statistics ``E``, ``H``,
  ``R``; a step changing ``M`` by more than 10 % of ``max|M|`` is rejected and ``α`` halved;
  optional meta-learning of ``α``;
- forgetting schedule ``λ ← τ_λ λ + λ_final (1 − τ_λ)``.

Where we differ from or add to REFERENCES (each explained where it is coded): the centred
sample is ``x̃ = √(λW_old/W)(x − mean_old)``, which makes β the exact weighted least-squares
slope (with ``x − mean_new`` it is off by ~1 % after 300 samples); the leverage ``h`` includes
the offset (``z = [x − mean; 1]``); each sample carries the share ``w/W`` of the penalty's
gradient; the LOO statistics and the metric learning start only once a field has data
enough; P is kept from winding up along directions the data never excite.

Three implementations of the update share one packed state array (one row per field): the
compiled one used by default (numba, field by field in scalar code), the vectorised one (all
active fields at once, one gather and one scatter per sample) and a plain per-field loop
written separately from the same equations, kept as the benchmark baseline and as a
cross-check in the tests. Each takes the model's settings and fields explicitly. The modules:

- ``learner``: the :class:`RFWR` estimator (hyperparameters, learning API, prediction);
- ``settings``: the checked hyperparameters and what is derived from them (``model.settings``);
- ``layout``: the packed per-field state (``model.fields``, one row per field) and adding and
  pruning fields;
- ``compiled``: the compiled update and prediction (``model.engine = "compiled"``, the default);
- ``engine``: the vectorised update (``model.engine = "vectorized"``);
- ``reference``: the per-field update (``model.engine = "reference"``);
- ``persistence``: ``save`` and ``load`` (``.npz``, no pickle);
- ``constants``, ``kernels``, ``validation``: the fixed thresholds, the kernels, the
  argument checks.
"""

from __future__ import annotations

from lab.learners.rfwr.learner import RFWR

__all__ = ["RFWR"]
