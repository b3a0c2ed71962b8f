"""A domain's physics as its task and its experts see it: the noise-free, undelayed MuJoCo
model and data of an env, with named accessors (dm_control's ``Physics``).

A domain subclasses ``Physics`` in its ``physics.py`` (``cart_position()`` instead of index
arithmetic) and names the accessor of each task-state coordinate in ``state_accessors``; the
env holds one instance as ``env.unwrapped.physics``. ``render(camera)`` renders a camera
channel's frame off-screen, one renderer per frame size and fog, made when first asked for (an
env made only to read its spaces opens no GL context).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import numpy as np

from lab.sim import Renderer

if TYPE_CHECKING:
    from lab.envs.channels import Camera
    from lab.sim import Simulation


class Physics:
    """The noise-free physics of one env (``simulation``: its ``lab.sim.Simulation``)."""

    # The accessor of each task-state coordinate, in the task's ``state_names`` order.
    state_accessors: ClassVar[tuple[str, ...]] = ()

    def __init__(self, simulation: Simulation) -> None:
        self.simulation = simulation
        self.model = simulation.model
        self.data = simulation.data
        self._renderers: dict[tuple[int, int, bool], Renderer] = {}

    @property
    def control_dt(self) -> float:
        """Seconds per control step."""
        return self.simulation.control_dt

    @property
    def time(self) -> float:
        return float(self.data.time)

    def render(self, camera: Camera) -> np.ndarray:
        """The frame ``camera`` (a channel: name, size, fog) sees now, ``(height, width, 3)`` uint8."""
        return self.renderer(camera).render(self.data, camera.name)

    def renderer(self, camera: Camera) -> Renderer:
        """The off-screen renderer of ``camera``'s frame size and fog (made when first asked for)."""
        kind = (camera.width, camera.height, camera.fog)
        if kind not in self._renderers:
            self._renderers[kind] = Renderer(self.model, camera.width, camera.height, fog=camera.fog)
        return self._renderers[kind]

    def close(self) -> None:
        """Release the renderers' GL contexts."""
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
