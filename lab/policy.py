"""The policy face shared by experts and learned policies (DESIGN.md, "Policies").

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
