"""Named accessors of the moth arena's true physics, dm_control style (``env.unwrapped.physics``)."""

from __future__ import annotations

from lab.angles import wrap_float
from lab.domains.moth.forest import Forest
from lab.envs import Physics


class MothPhysics(Physics):
    """The arena's physics: the moth's slides and yaw, and ``forest`` (the trunks the task planted)."""

    forest: Forest
    state_accessors = ("x", "y", "heading", "yaw_rate")

    def x(self) -> float:
        """The moth's position east of the arena's centre (m)."""
        return float(self.data.qpos[0])

    def y(self) -> float:
        """The moth's position north of the arena's centre (m)."""
        return float(self.data.qpos[1])

    def heading(self) -> float:
        """The moth's heading (rad, from +x, counter-clockwise), wrapped to [-pi, pi)."""
        return wrap_float(float(self.data.qpos[2]))

    def yaw_rate(self) -> float:
        """The arena's rotation of the moth (rad/s, counter-clockwise: a left turn)."""
        return float(self.data.qvel[2])

    def nearest_tree(self) -> tuple[int, float]:
        """The nearest trunk's index and the distance (m) from the moth's centre to its surface."""
        return self.forest.nearest(self.x(), self.y())
