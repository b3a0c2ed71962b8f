"""The policy face shared by experts and learned policies (docs/architecture.md, section 3).

A policy is the dual of an environment: observations in, actions out. ``reset()`` starts an
episode, ``act(o)`` returns the expected action given everything seen so far, and
``observe(a)`` conditions the policy on the action actually executed (a dynamic policy updates
its filter; a reactive one may ignore it).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Policy(ABC):
    """Base class of every policy in the lab."""

    def reset(self) -> None:
        """Forget the episode so far (reactive policies have nothing to forget)."""

    @abstractmethod
    def act(self, observation: np.ndarray) -> np.ndarray:
        """The action for ``observation``, as a float64 vector."""

    def observe(self, action: np.ndarray) -> None:
        """Condition on the action that was executed after the last ``act``."""

    def run_native(self, step, plant: np.ndarray, observation: np.ndarray, steps: int) -> int | None:
        """Optional fast path of ``lab.rollout.rollout``: up to ``steps`` rounds of ``act``,
        ``step`` and ``observe`` in compiled code. ``step`` is a C function
        ``status = step(plant, command, executed, observation)`` (``lab.sim.native``'s
        ``PLANT_STEP_SIGNATURE``) that executes ``command`` in the plant, writes the executed
        action into ``executed`` and the next observation into ``observation`` (it starts as
        the current one); stop at the first nonzero status and return it, else return 0. The
        default returns ``None``: no native run (nothing done; the Python loop runs)."""
        return None
