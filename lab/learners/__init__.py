"""Learners, each with a scikit-learn face (``fit`` returns self, learned attributes end in
``_``) and, where it makes a policy, the policy face of ``lab.policy.Policy``. They see arrays,
trajectories and policies, never a domain: no env id, model file or paper constant.

- ``policy_id/``: demonstration policies (000): ``MeanPolicy``, ``RidgePolicy``,
  ``KernelPolicy`` (reactive), ``N4SIDPolicy`` (on the ``subspace`` algorithms),
  ``HSEPSRPolicy`` (dynamic), ``DAgger``; ``evaluation`` and ``crossval``.
- ``lqr/``: LQR from demonstration (001 §2.2): ``fit_linear_policy`` / ``fit_linear_model``
  (K_demo, f_demo), ``QLearningLQR``, ``ModelBasedVLearningLQR``, ``offline_policy_iteration``.
- ``ctd/``: continuous-time TD (001 §2.1): ``CTDAgent`` (CTD with RFWR critic, model and
  actor) and ``learning_run`` (trial-by-trial learning, with DYNA's mental trials).
- ``rfwr/``: function approximation, ``RFWR`` (receptive field weighted regression).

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
    "RFWR": "lab.learners.rfwr",
    "CTDAgent": "lab.learners.ctd.agent",
    "learning_run": "lab.learners.ctd.dyna",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'lab.learners' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
