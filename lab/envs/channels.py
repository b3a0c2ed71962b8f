"""Observation channels: what a task declares its observation to be.

A task lists named channels: ``Sensors`` (a group of MJCF sensors read into the observation
vector, each reading with its channel name and unit) and ``Camera`` (a rendered view with its
frame size and rate). A task with sensor groups only has a flat ``Box`` observation (the
groups concatenated in order); a task with a camera has a ``Dict`` observation with one entry
per channel name: a sensor group's readings as a float64 vector, a camera's latest frame as a
``(height, width, 3)`` uint8 RGB array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Relative slack when checking that a camera's rate divides the control rate (60 / 30 in
# floating point is exact, 60 / (60 / 7) is not).
_RATE_TOLERANCE = 1e-9


def _check_name(kind: str, name: str) -> None:
    # Channel names become keys of a Dict space, of .npz entries and of HDF5 groups, where a
    # "/" would nest.
    if not isinstance(name, str) or not name or "/" in name:
        raise ValueError(f"{kind} channel name must be a non-empty string without '/', got {name!r}")


@dataclass(frozen=True)
class Sensors:
    """A group of MJCF sensors in the observation: ``sensors`` (MJCF names), the ``labels``
    their readings appear under (e.g. ``theta``) and their ``units``, one per reading: a
    sensor of dimension one has one label, a gyro three (``gyro_x``, ``gyro_y``, ``gyro_z``).
    The env checks the count against the model's sensor dimensions."""

    name: str
    sensors: tuple[str, ...]
    labels: tuple[str, ...]
    units: tuple[str, ...]

    def __post_init__(self):
        _check_name("Sensors", self.name)
        if not self.sensors or len(self.labels) != len(self.units) or len(self.labels) < len(self.sensors):
            raise ValueError(f"Sensors {self.name!r}: need a label and a unit per reading (at least one per sensor), "
                             f"got {len(self.sensors)} sensors, {len(self.labels)} labels, {len(self.units)} units")


@dataclass(frozen=True)
class Camera:
    """A rendered view in the observation: the MJCF camera ``name``, the frame size in pixels,
    the rate in Hz (``None``: a frame every control step) and whether the model's fog is drawn
    (a visibility range, ``lab.sim.Renderer``'s ``fog``).

    A camera slower than the control rate renders on every k-th control step (k = control
    rate / camera rate, a whole number) and its channel holds the last frame in between.
    Under ``EnvConfig.observation_delay`` the channel lags by ``round(delay * rate)`` whole
    frames (7 frames for 120 ms at 60 Hz: 116.7 ms).
    """

    name: str
    width: int
    height: int
    rate_hz: float | None = None
    fog: bool = False

    def __post_init__(self):
        _check_name("Camera", self.name)
        if self.width < 1 or self.height < 1:
            raise ValueError(f"Camera {self.name!r}: width and height must be >= 1 pixel, got {self.width}x{self.height}")
        if self.rate_hz is not None and not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"Camera {self.name!r}: rate_hz must be positive and finite, or None, got {self.rate_hz}")

    @property
    def shape(self) -> tuple[int, int, int]:
        """The frame's array shape, ``(height, width, 3)``."""
        return (self.height, self.width, 3)

    def frame_rate(self, control_rate_hz: float) -> float:
        """Frames per second under ``control_rate_hz``."""
        return float(control_rate_hz) if self.rate_hz is None else float(self.rate_hz)

    def frame_interval(self, control_rate_hz: float) -> int:
        """Control steps per frame; refuses a rate that does not divide the control rate."""
        ratio = control_rate_hz / self.frame_rate(control_rate_hz)
        k = round(ratio)
        if k < 1 or abs(ratio - k) > _RATE_TOLERANCE * ratio:
            raise ValueError(
                f"Camera {self.name!r}: rate {self.rate_hz:g} Hz must divide the control rate "
                f"{control_rate_hz:g} Hz (a frame every whole number of control steps; ratio {ratio:.6g}); "
                f"use {control_rate_hz:g} / k Hz for a whole k >= 1"
            )
        return k

    def delay_frames(self, delay_seconds: float, control_rate_hz: float) -> int:
        """Whole frames by which the channel lags a delay of ``delay_seconds`` (rounded)."""
        return int(round(delay_seconds * self.frame_rate(control_rate_hz)))
