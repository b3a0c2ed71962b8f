"""Demonstration data: trajectories, their validation, and .npz and Minari I/O.

``Trajectory`` holds one demonstration (times, observations, actions and optionally states,
per-camera images and info); ``Demonstrations`` an ordered collection of them with channel
names, units, sensor groups, cameras, a rate and the env spec they were recorded under. Every constructor and loader validates shapes, dtypes, finiteness and monotonic
time and raises ``DemonstrationError`` naming the offending file, trajectory, field and index.
"""

from lab.data.minari_io import from_minari, to_minari
from lab.data.npz import load_npz, save_npz
from lab.data.trajectory import DemonstrationError, Demonstrations, Trajectory, equal

__all__ = [
    "Trajectory",
    "Demonstrations",
    "DemonstrationError",
    "equal",
    "save_npz",
    "load_npz",
    "to_minari",
    "from_minari",
]
