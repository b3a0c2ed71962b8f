"""Observation channels: what a task declares its observation to be.

A task lists named channels: ``Sensors`` (a group of MJCF sensors read into the observation
vector, each reading with its channel name and unit) and ``Camera`` (a rendered view with its
frame size and rate). A task with sensor groups only has a flat ``Box`` observation (the
groups concatenated in order); a task with a camera has a ``Dict`` observation with one entry
per channel name.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Sensors:
    """A group of MJCF sensors in the observation: ``sensors`` (MJCF names, each of dimension
    one), the channel ``labels`` they appear under (e.g. ``theta``) and their ``units``."""

    name: str
    sensors: tuple[str, ...]
    labels: tuple[str, ...]
    units: tuple[str, ...]

    def __post_init__(self):
        if not self.sensors or not (len(self.sensors) == len(self.labels) == len(self.units)):
            raise ValueError(f"Sensors {self.name!r}: need as many labels and units as sensors (at least one), got "
                             f"{len(self.sensors)} sensors, {len(self.labels)} labels, {len(self.units)} units")


@dataclass(frozen=True)
class Camera:
    """A rendered view in the observation: the MJCF camera ``name``, the frame size in pixels
    and the rate in Hz (``None``: a frame every control step)."""

    name: str
    width: int
    height: int
    rate_hz: float | None = None

    def __post_init__(self):
        if self.width < 1 or self.height < 1:
            raise ValueError(f"Camera {self.name!r}: width and height must be >= 1 pixel, got {self.width}x{self.height}")
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise ValueError(f"Camera {self.name!r}: rate_hz must be positive or None, got {self.rate_hz}")
