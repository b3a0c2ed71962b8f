"""Named accessors of the arm-held pole's true (noise-free, undelayed) physics, dm_control
style (``env.unwrapped.physics``). The task's state is Cartesian: the fingertip from its
home (x forward, y left) and the pole's tilts toward +x and +y (the angles of its axis'
projections on the x-z and y-z planes, as the vision system measures them)."""

from __future__ import annotations

import math

import numpy as np

from lab.domains.arm_pole import constants
from lab.envs import Physics
from lab.sim import mechanics


class ArmPolePhysics(Physics):
    """The arm and the pole on its fingertip: the fingertip's place and the pole's tilts."""

    state_accessors = ("fingertip_x", "fingertip_x_velocity", "pole_tilt_x", "pole_tilt_x_rate",
                       "fingertip_y", "fingertip_y_velocity", "pole_tilt_y", "pole_tilt_y_rate")

    def _site_id(self, name: str) -> int:
        cache = self.__dict__.setdefault("_site_ids", {})
        if name not in cache:
            cache[name] = self.model.site(name).id
        return cache[name]

    def fingertip_position(self) -> np.ndarray:
        """The fingertip (m) from its home, (x, y, z)."""
        return self.data.site_xpos[self._site_id("fingertip")] - np.asarray(constants.FINGERTIP_HOME)

    def fingertip_velocity(self) -> np.ndarray:
        return mechanics.site_velocity(self.model, self.data, self._site_id("fingertip"))[1]

    def pole_axis(self) -> np.ndarray:
        """The unit vector from the pivot along the pole."""
        data = self.data
        axis = data.site_xpos[self._site_id("pole_top")] - data.site_xpos[self._site_id("fingertip")]
        return axis / np.linalg.norm(axis)

    def pole_tilts(self) -> tuple[np.ndarray, np.ndarray]:
        """The pole's tilts (theta_x, theta_y) and their rates."""
        nx, ny, nz = self.pole_axis().tolist()
        wx, wy, wz = mechanics.site_velocity(self.model, self.data, self._site_id("pole_top"))[0].tolist()
        # The axis' rate n_dot = omega x n, written out (np.cross costs more than the rest of the state).
        dx, dy, dz = wy * nz - wz * ny, wz * nx - wx * nz, wx * ny - wy * nx
        angles = np.array([math.atan2(nx, nz), math.atan2(ny, nz)])
        rates = np.array([(dx * nz - nx * dz) / (nx * nx + nz * nz), (dy * nz - ny * dz) / (ny * ny + nz * nz)])
        return angles, rates

    def fingertip_x(self) -> float:
        return float(self.fingertip_position()[0])

    def fingertip_y(self) -> float:
        return float(self.fingertip_position()[1])

    def fingertip_x_velocity(self) -> float:
        return float(self.fingertip_velocity()[0])

    def fingertip_y_velocity(self) -> float:
        return float(self.fingertip_velocity()[1])

    def pole_tilt_x(self) -> float:
        return float(self.pole_tilts()[0][0])

    def pole_tilt_y(self) -> float:
        return float(self.pole_tilts()[0][1])

    def pole_tilt_x_rate(self) -> float:
        return float(self.pole_tilts()[1][0])

    def pole_tilt_y_rate(self) -> float:
        return float(self.pole_tilts()[1][1])
