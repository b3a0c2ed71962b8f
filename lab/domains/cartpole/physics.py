"""Named accessors of the cart-pole's true (noise-free, undelayed) physics, dm_control style:
``cart_position()`` instead of index arithmetic (``env.unwrapped.physics``)."""

from __future__ import annotations

from lab.envs import Physics


class CartPolePhysics(Physics):
    """The cart-pole's physics: the cart on its slider, the pole on its hinge."""

    # The accessor of each task-state coordinate, in ``state_names`` order (x, x_dot, theta, theta_dot).
    state_accessors = ("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity")

    def cart_position(self) -> float:
        return float(self.data.joint("slider").qpos[0])

    def cart_velocity(self) -> float:
        return float(self.data.joint("slider").qvel[0])

    def pole_angle(self) -> float:
        return float(self.data.joint("hinge").qpos[0])

    def pole_angular_velocity(self) -> float:
        return float(self.data.joint("hinge").qvel[0])
