"""Named accessors of the moth arena's true physics, dm_control style. Mixed into every moth task."""

from __future__ import annotations

from lab.angles import wrap_float
from lab.domains.moth.forest import Forest


class MothPhysics:
    """Accessors over ``self._physics`` (the task's noise-free ``lab.sim.Simulation``) and
    ``self.forest`` (the trunks the task planted)."""

    forest: Forest
    state_accessors = ("x", "y", "heading", "yaw_rate")

    def x(self) -> float:
        """The moth's position east of the arena's centre (m)."""
        return float(self._physics.data.qpos[0])

    def y(self) -> float:
        """The moth's position north of the arena's centre (m)."""
        return float(self._physics.data.qpos[1])

    def heading(self) -> float:
        """The moth's heading (rad, from +x, counter-clockwise), wrapped to [-pi, pi)."""
        return wrap_float(float(self._physics.data.qpos[2]))

    def yaw_rate(self) -> float:
        """The arena's rotation of the moth (rad/s, counter-clockwise: a left turn)."""
        return float(self._physics.data.qvel[2])

    def nearest_tree(self) -> tuple[int, float]:
        """The nearest trunk's index and the distance (m) from the moth's centre to its surface."""
        return self.forest.nearest(self.x(), self.y())

    def collided(self) -> bool:
        """True once a trunk's surface is nearer than the moth's half wingspan."""
        from lab.domains.moth.constants import MOTH_RADIUS

        return self.nearest_tree()[1] < MOTH_RADIUS
