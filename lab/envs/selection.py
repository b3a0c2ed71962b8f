"""Part of a lab env's observation: the entries named by their labels.

000's learners see less than the env observes (the slotcar's learners only the gyro's yaw
rate of the six IMU readings); ``select_observations`` gives a policy that view, with the
labels kept so that recorded demonstrations still name their columns.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np

__all__ = ["ObservationSubset", "label_columns", "select_observations"]


def label_columns(names: Sequence[str], labels: Sequence[str]) -> np.ndarray:
    """The columns of ``labels`` (in that order) among the observation labels ``names``; a
    ValueError naming the unknown labels (or that none was given) and the known ones."""
    names, labels = tuple(names), tuple(labels)
    unknown = [label for label in labels if label not in names]
    if not labels or unknown:
        raise ValueError(f"unknown or no labels {unknown or list(labels)}; the observation's labels are {list(names)}")
    return np.array([names.index(label) for label in labels])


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
        try:
            self.index = label_columns(names, labels)
        except ValueError as error:
            raise ValueError(f"select_observations: {error}") from None
        self.observation_names = labels
        space = env.observation_space
        self.observation_space = gym.spaces.Box(space.low[self.index], space.high[self.index], dtype=space.dtype)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return np.asarray(observation)[self.index]


def select_observations(env: gym.Env, labels: Sequence[str]) -> ObservationSubset:
    """``env`` observing only the entries ``labels``, e.g. ``("gyro_z",)`` of the slotcar's IMU."""
    return ObservationSubset(env, labels)
