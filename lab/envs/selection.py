"""Part of a lab env's observation: the entries named by their labels.

000's learners see less than the env observes (the slotcar's learners only the gyro's yaw
rate of the six IMU readings); ``select_observations`` gives a policy that view, with the
labels kept so that recorded demonstrations still name their columns.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np

__all__ = ["ObservationSubset", "select_observations"]


class ObservationSubset(gym.ObservationWrapper):
    """The entries ``labels`` (in that order) of a vector observation labelled
    ``env.unwrapped.observation_names``; ``observation_names`` says what is left."""

    def __init__(self, env: gym.Env, labels: Sequence[str]):
        super().__init__(env)
        names = tuple(getattr(env.unwrapped, "observation_names", ()))
        if not isinstance(env.observation_space, gym.spaces.Box) or len(env.observation_space.shape) != 1:
            what = env.spec.id if env.spec else type(env.unwrapped).__name__
            raise ValueError(f"select_observations needs a vector (Box) observation; {what} observes {env.observation_space}")
        labels = tuple(labels)
        unknown = [label for label in labels if label not in names]
        if not labels or unknown:
            raise ValueError(f"select_observations: unknown or no labels {list(unknown) or list(labels)}; "
                             f"the observation's labels are {list(names)}")
        self.index = np.array([names.index(label) for label in labels])
        self.observation_names = labels
        space = env.observation_space
        self.observation_space = gym.spaces.Box(space.low[self.index], space.high[self.index], dtype=space.dtype)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return np.asarray(observation)[self.index]


def select_observations(env: gym.Env, labels: Sequence[str]) -> ObservationSubset:
    """``env`` observing only the entries ``labels``, e.g. ``("gyro_z",)`` of the slotcar's IMU."""
    return ObservationSubset(env, labels)
