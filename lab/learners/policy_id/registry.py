"""000's five policy learners by name, each with its hyperparameters left to time-blocked
cross-validation on the training data ("auto"): what the experiments compare and what
``lab render --policy NAME`` fits."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lab.learners.policy_id.policies import PolicyLearner

__all__ = ["DYNAMIC", "POLICY_LEARNERS", "REACTIVE", "make_policy_learner"]

POLICY_LEARNERS = ("mean", "ridge", "kernel", "n4sid", "hsepsr")
REACTIVE = ("ridge", "kernel")  # previous action and observation in, action out
DYNAMIC = ("n4sid", "hsepsr")  # a filter over the history


def make_policy_learner(name: str, seed: int = 0) -> PolicyLearner:
    """A fresh, unfitted learner ``name`` (one of ``POLICY_LEARNERS``); ``seed`` seeds the
    random features of the kernel and HSE-PSR learners."""
    # Imported here, so that reading the names (a CLI's choices) loads no learner.
    from lab.learners.policy_id.hsepsr import HSEPSRPolicy
    from lab.learners.policy_id.n4sid import N4SIDPolicy
    from lab.learners.policy_id.reactive import KernelPolicy, MeanPolicy, RidgePolicy

    makers = {
        "mean": lambda: MeanPolicy(),
        "ridge": lambda: RidgePolicy(alpha="auto"),
        "kernel": lambda: KernelPolicy(alpha="auto", bandwidth_scale="auto", seed=seed),
        "n4sid": lambda: N4SIDPolicy(order="auto"),
        "hsepsr": lambda: HSEPSRPolicy(ridge="auto", seed=seed),
    }
    if name not in makers:
        raise ValueError(f"no policy learner {name!r}; the learners are {list(POLICY_LEARNERS)}")
    return makers[name]()
