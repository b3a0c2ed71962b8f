"""Named accessors of the pendulum's true (noise-free, undelayed) physics, dm_control style.
Mixed into every pendulum task."""

from __future__ import annotations

from lab.angles import wrap_angle


class PendulumPhysics:
    """Accessors over ``self._physics`` (the task env's noise-free ``lab.sim.Simulation``)."""

    # The accessor of each task-state coordinate, in ``state_names`` order (theta, theta_dot).
    state_accessors = ("angle", "angular_velocity")

    def angle(self) -> float:
        """Pole angle wrapped to [-pi, pi), 0 upright."""
        return float(wrap_angle(self._physics.data.joint("hinge").qpos[0]))

    def angular_velocity(self) -> float:
        return float(self._physics.data.joint("hinge").qvel[0])
