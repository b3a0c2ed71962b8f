"""The slotcar's task: race laps on the 14 m track (000 §4.1, Fig. 2).

Command: the motor's supply, 0–255 (000: "a number between 0 and 255"), at 10 Hz. Observation:
the hood IMU, gyro (rad/s) then accelerometer (m/s²), each in the car's frame; 000's learners
use the gyro's yaw rate (``gyro_z``). The state is MuJoCo's whole ``[qpos, qvel]`` (the car's
x, y, z, yaw, roll, pitch and the rear axle's angle, then their rates). Reward: metres of
progress along the slot in the step (the track-direction speed times the step). The episode
fails when the car de-slots (``SlotcarPhysics.deslotted``). ``info`` carries the true arc
position, the laps completed, the lap progress so far and whether the car is in the slot.

The imprecision 000 describes (Fig. 2B: replaying the expert's commands drifts out of phase)
comes from the physics (wheelspin, the tail sliding, dynamic braking) and the default seeded
noise: the motor's supply varies step to step (``actuator_noise_std``, counts), the track's
bumps push the car (``disturbance_std``, N on the car's x and y), and the IMU is noisy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lab.domains.slotcar import constants
from lab.domains.slotcar.physics import JOINTS, SlotcarPhysics
from lab.envs import Camera, EnvConfig, MujocoEnv, Sensors


@dataclass(frozen=True)
class SlotcarConfig(EnvConfig):
    """Slotcar settings; 000's 5000 steps at 10 Hz are the default episode. ``start_spread``:
    the start's arc position is drawn from U(0, spread) m (0: on the start line)."""

    control_rate_hz: float = constants.CONTROL_RATE_HZ
    episode_seconds: float = 500.0
    sensor_noise_std: dict = field(default_factory=lambda: dict(constants.IMU_NOISE_STD))
    actuator_noise_std: float = constants.SUPPLY_NOISE_COUNTS
    disturbance_std: dict = field(default_factory=lambda: {"x": constants.BUMP_FORCE_STD, "y": constants.BUMP_FORCE_STD})
    start_spread: float = 0.0
    render_camera: str = constants.OVERHEAD_CAMERA
    render_width: int = 640
    render_height: int = 360

    LIMITS = {"start_spread": "non-negative"}


class SlotcarRace(SlotcarPhysics, MujocoEnv):
    model_name = "slotcar"
    config_class = SlotcarConfig
    observation_channels = (
        Sensors("imu", sensors=("gyro", "accelerometer"),
                labels=("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"),
                units=("rad/s",) * 3 + ("m/s^2",) * 3),
    )
    action_names = ("command",)
    action_units = ("counts",)
    state_names = JOINTS + tuple(f"{name}_dot" for name in JOINTS)
    state_index = tuple(range(2 * len(JOINTS)))

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """At rest on the slot at arc position U(0, start_spread), heading along it."""
        return self.state_on_slot(rng.uniform(0.0, self.config.start_spread) if self.config.start_spread > 0 else 0.0)

    def state_on_slot(self, s: float) -> np.ndarray:
        """The state of the car at rest in the slot at arc position ``s`` (m), heading along it:
        where a race marshal puts a de-slotted car back (``reset(options={"state": ...})``)."""
        x, y, heading = self.track.pose(s)
        state = np.zeros(len(self.state_names))
        state[[0, 1, 3]] = x, y, heading
        return state

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        """Progress along the slot in one step (m): the velocity along the track's heading at
        the car's arc position, times the control period."""
        heading = self.track.heading(self.track.nearest(float(state[0]), float(state[1]))[0])
        along = state[7] * math.cos(heading) + state[8] * math.sin(heading)
        return float(along / self.config.control_rate_hz)

    def failed(self, state: np.ndarray) -> bool:
        return self.deslotted()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._progress = None
        return super().reset(seed=seed, options=options)

    def _info(self, state=None):
        info = super()._info(state)
        s = self.arc_position()
        if self._progress is None:  # the episode's first reading: progress counts from here
            self._last_s, self._progress = s, 0.0
        self._progress += self.track.arc_step(self._last_s, s)
        self._last_s = s
        info.update(arc_position=s, progress=self._progress, laps=int(self._progress // self.track.length),
                    in_slot=not self.deslotted())
        return info


class SlotcarRaceSeen(SlotcarRace):
    """The race with the overhead camera's view in the observation too (a ``Dict``: ``imu`` and
    ``overhead``), a frame of the whole track every control step, small enough for a policy on
    pixels (160x90) and rendered once per step, for learners that watch the car as the expert
    does."""

    observation_channels = SlotcarRace.observation_channels + (
        Camera(constants.OVERHEAD_CAMERA, constants.OBSERVED_FRAME[0], constants.OBSERVED_FRAME[1]),)
