"""Learners, each with a scikit-learn face (``fit`` returns self, learned attributes end in
``_``) and, where it makes a policy, the policy face of ``lab.policy.Policy`` (``reset``,
``act``, ``observe``). They see arrays, trajectories and policies, never a domain: no env id,
model file or paper constant. Every learner that learns from demonstrations does so by
``fit(demos) -> self`` (``demos``: a ``lab.data.Demonstrations``, a ``Trajectory`` or a list).

===========================  ==============================================  ===========================================
learner                      what ``fit(demos)`` learns                      what it exposes
===========================  ==============================================  ===========================================
``MeanPolicy``               the mean action (000's baseline)                ``act``; ``params_``
``RidgePolicy``              ridge regression of the action on a lag window  ``coef_``; ``chosen_params_`` (CV)
``KernelPolicy``             kernel ridge regression (Nystroem when large)   ``bandwidth_``; ``chosen_params_``
``N4SIDPolicy``              a linear dynamic policy by subspace ID (PBSID)  ``A_ B_ C_ D_ K_``, ``eigenvalues_``
``HSEPSRPolicy``             a kernel predictive-state policy (HSE-PSR)      its features; ``chosen_params_``
``DAgger``                   rounds of a policy learner on expert labels     ``policies_``, ``history_``
``PredictiveLQR``            001's pole model by RFWR, u = x_dd observed     ``model_``, ``gain_``, ``slopes(axis)``
``LaggedLinearPolicy``       one trial's regressed policy, its alignment     ``lag_``, ``past_commands_``, ``W_``
``CTDAgent``                 the actor and/or model primed (``actor=``,      ``critic``, ``model``, ``actor``; learns
                             ``model=``); the critic learns online           online in ``observe``
===========================  ==============================================  ===========================================

Learners that learn from the transitions they see, not from demonstrations: ``QLearningLQR``
and ``ModelBasedVLearningLQR`` (001 §2.2, started from ``fit_linear_policy`` /
``fit_linear_model`` of a demonstration), ``offline_policy_iteration``, and ``RFWR`` itself
(``update``, ``update_batch``: function approximation).

- ``policy_id/``: demonstration policies (000) on the ``subspace`` algorithms, ``DAgger``,
  ``evaluation`` and ``crossval``.
- ``lqr/``: LQR from demonstration (001 §2.2-2.3).
- ``ctd/``: continuous-time TD (001 §2.1): ``CTDAgent`` and ``learning_run`` (trial-by-trial
  learning, with DYNA's mental trials).
- ``rfwr/``: receptive field weighted regression.

Modules are imported on first use of a name, so ``import lab.learners`` stays cheap;
``_EXPORTS`` names the module (full dotted path) each name comes from.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "MeanPolicy": "lab.learners.policy_id.reactive",
    "RidgePolicy": "lab.learners.policy_id.reactive",
    "KernelPolicy": "lab.learners.policy_id.reactive",
    "N4SIDPolicy": "lab.learners.policy_id.n4sid",
    "HSEPSRPolicy": "lab.learners.policy_id.hsepsr",
    "DAgger": "lab.learners.policy_id.dagger",
    "PolicyLearner": "lab.learners.policy_id.policies",
    "expected_action_rmse": "lab.learners.policy_id.evaluation",
    "normalised_rmse": "lab.learners.policy_id.evaluation",
    "closed_loop_score": "lab.learners.policy_id.evaluation",
    "time_blocked_folds": "lab.learners.policy_id.crossval",
    "fit_linear_policy": "lab.learners.lqr.linear_fit",
    "fit_linear_model": "lab.learners.lqr.linear_fit",
    "QLearningLQR": "lab.learners.lqr.lqr_q",
    "ModelBasedVLearningLQR": "lab.learners.lqr.lqr_v",
    "offline_policy_iteration": "lab.learners.lqr.lqr_v",
    "PredictiveLQR": "lab.learners.lqr.predictive",
    "LaggedLinearPolicy": "lab.learners.lqr.lagged_policy",
    "RFWR": "lab.learners.rfwr",
    "CTDAgent": "lab.learners.ctd.agent",
    "learning_run": "lab.learners.ctd.dyna",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'lab.learners' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
