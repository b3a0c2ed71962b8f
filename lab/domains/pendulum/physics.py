"""Named accessors of the pendulum's true (noise-free, undelayed) physics, dm_control style
(``env.unwrapped.physics``)."""

from __future__ import annotations

from lab.angles import wrap_angle
from lab.envs import Physics


class PendulumPhysics(Physics):
    """The pendulum's physics: one hinge."""

    # The accessor of each task-state coordinate, in ``state_names`` order (theta, theta_dot).
    state_accessors = ("angle", "angular_velocity")

    def angle(self) -> float:
        """Pole angle wrapped to [-pi, pi), 0 upright."""
        return float(wrap_angle(self.data.joint("hinge").qpos[0]))

    def angular_velocity(self) -> float:
        return float(self.data.joint("hinge").qvel[0])
