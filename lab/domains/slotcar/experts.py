"""The slotcar's demonstrator: 000's robot driver, which watches the car from an overhead camera.

000 (§4.1): "An optimal policy was demonstrated by a robotic system using an overhead camera to
track the position of the car on the track and then using the estimated position to modulate
the speed of the car." Ours, in three parts:

1. **Where the car is.** The roof marker's true position projected into the overhead camera
   (``physics.OverheadCamera``: the MJCF camera's pinhole model), plus Gaussian pixel noise,
   then back onto the marker's plane and onto the track: an arc position, as a camera tracker
   would measure it. (Projection instead of rendering each frame: ``tests/domains/test_slotcar.py``
   checks that the projection agrees with the marker found by OpenCV in a rendered frame.)
2. **How fast to go there.** A minimum-lap-time speed profile ``v*(s)`` (CasADi/IPOPT) under the
   car's limits: lateral acceleration ``v^2 |kappa| <= LATERAL_LIMIT`` (its de-slot limit times a
   safety margin) and longitudinal acceleration and braking limits, periodic over the lap.
3. **How to get that speed.** The motor's steady-state command for ``v*`` at the next step's
   position (feedforward from the motor constants) plus proportional feedback on the speed
   measured by the camera (arc distance between frames), clipped to 0–255.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from lab.domains.slotcar import constants
from lab.domains.slotcar.physics import OverheadCamera, overhead_camera
from lab.domains.slotcar.track import Track
from lab.policy import Policy

# The driver's limits and gains (ours; the de-slot limit measured on the model:
# tests/domains/test_slotcar.py::test_the_car_deslots_when_a_curve_is_taken_too_fast).
LATERAL_LIMIT = 5.0  # m/s^2 the profile allows in a curve
ACCELERATION_LIMIT = 4.0  # m/s^2 the profile asks for along a straight
BRAKING_LIMIT = 6.0  # m/s^2
TOP_SPEED = 4.0  # m/s
PROFILE_STEP = 0.05  # m between the profile's samples
SPEED_GAIN = 30.0  # counts per m/s of speed error
CAMERA_WIDTH, CAMERA_HEIGHT = 640, 360  # the tracker's frame (pixels)
PIXEL_NOISE = 0.7  # pixels (std) of the tracker's marker position


@dataclass(frozen=True)
class SpeedProfile:
    """Target speed ``speeds[i]`` (m/s) at arc position ``positions[i]`` (m), periodic over a lap."""

    positions: np.ndarray
    speeds: np.ndarray
    lap_length: float

    def __call__(self, s) -> np.ndarray:
        s = np.mod(np.asarray(s, dtype=np.float64), self.lap_length)
        return np.interp(s, np.append(self.positions, self.lap_length), np.append(self.speeds, self.speeds[0]))

    @property
    def lap_time(self) -> float:
        """The lap time the profile plans (s): trapezoidal in 1/v."""
        v = np.append(self.speeds, self.speeds[0])
        ds = np.diff(np.append(self.positions, self.lap_length))
        return float(np.sum(ds * 2.0 / (v[:-1] + v[1:])))


def plan_speed_profile(track: Track, *, lateral_limit: float = LATERAL_LIMIT,
                       acceleration_limit: float = ACCELERATION_LIMIT, braking_limit: float = BRAKING_LIMIT,
                       top_speed: float = TOP_SPEED, step: float = PROFILE_STEP) -> SpeedProfile:
    """The minimum-lap-time speed profile over ``track`` (CasADi, IPOPT).

    Variables: the speed at ``n`` samples a ``step`` apart. Minimise the lap time
    ``sum 2 ds / (v_i + v_{i+1})`` subject to ``v_i^2 kappa_i <= lateral_limit`` (``kappa_i`` the
    largest |curvature| within half a step, so a curve's entry speed holds at its first
    sample), ``(v_{i+1}^2 - v_i^2) / 2 ds`` within ``[-braking_limit, acceleration_limit]``,
    ``0.1 <= v_i <= top_speed``, periodic (the last sample leads to the first).
    """
    n = int(math.ceil(track.length / step))
    ds = track.length / n
    s = np.arange(n) * ds
    probes = s[:, None] + ds * np.linspace(-0.5, 0.5, 11)[None, :]
    kappa = np.abs(track.curvature(probes)).max(axis=1)
    v_cap = np.minimum(top_speed, np.sqrt(lateral_limit / np.maximum(kappa, 1e-9)))
    opti = ca.Opti()
    v = opti.variable(n)
    v_next = ca.vertcat(v[1:], v[0])
    opti.minimize(ca.sum1(2.0 * ds / (v + v_next)))
    opti.subject_to(opti.bounded(0.1, v, v_cap))
    opti.subject_to(opti.bounded(-2.0 * braking_limit * ds, v_next ** 2 - v ** 2, 2.0 * acceleration_limit * ds))
    opti.set_initial(v, np.minimum(v_cap, 1.0))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-8, "max_iter": 500})
    try:
        solution = opti.solve()
    except RuntimeError as error:
        raise RuntimeError(f"the slotcar speed profile did not solve: {error}") from None
    return SpeedProfile(s, np.asarray(solution.value(v), dtype=np.float64).ravel(), track.length)


def steady_command(speed) -> np.ndarray:
    """The command whose motor no-load speed matches the rear wheels rolling at ``speed``
    (counts): the dcmotor's torque vanishes there, so it is what holds a speed on a straight
    against the little drag the car has."""
    axle_speed = np.asarray(speed, dtype=np.float64) / constants.REAR_WHEEL_RADIUS
    return constants.COMMAND_MAX * constants.GEAR_RATIO * axle_speed / constants.MOTOR_NO_LOAD_SPEED


class OverheadCameraDriver(Policy):
    """000's demonstrator (module docstring). It ignores the IMU observation it is given: it
    sees the car through ``camera`` (the projection of ``env``'s overhead camera), where
    ``locate()`` reads the marker's true position from ``env``."""

    def __init__(self, env, profile: SpeedProfile, camera: OverheadCamera, *, dt: float,
                 pixel_noise: float = PIXEL_NOISE, gain: float = SPEED_GAIN, seed: int = 0):
        self.env = env.unwrapped
        self.profile, self.camera, self.dt = profile, camera, float(dt)
        self.pixel_noise, self.gain = float(pixel_noise), float(gain)
        self.rng = np.random.default_rng(seed)
        self.track = self.env.task.track
        self.reset()

    def reset(self) -> None:
        self._last_s: float | None = None

    def measure(self) -> float:
        """The arc position the camera sees: the marker's projection plus pixel noise, back on
        the marker's plane, onto the track."""
        marker = self.env.physics.marker_position()
        pixel = self.camera.pixels(marker) + self.pixel_noise * self.rng.standard_normal(2)
        seen = self.camera.ground_point(pixel, float(marker[2]))
        # The marker sits behind the guide on the car's centreline: the track point nearest to
        # it lies close to the guide's; the offset along the lap is a constant the profile absorbs.
        return self.track.nearest(float(seen[0]), float(seen[1]))[0]

    def act(self, observation) -> np.ndarray:
        s = self.measure()
        speed = 0.0 if self._last_s is None else self.track.arc_step(self._last_s, s) / self.dt
        self._last_s = s
        target = float(self.profile(s + max(speed, 0.0) * self.dt))  # where this command will act
        command = steady_command(target) + self.gain * (target - speed)
        return np.array([min(max(command, 0.0), constants.COMMAND_MAX)])


_PROFILES: dict[tuple, SpeedProfile] = {}


def camera_driver(env, *, seed: int = 0) -> OverheadCameraDriver:
    """The overhead-camera driver for ``env`` (the profile is planned once per process)."""
    key = (constants.TRACK.length, LATERAL_LIMIT, ACCELERATION_LIMIT, BRAKING_LIMIT, TOP_SPEED, PROFILE_STEP)
    if key not in _PROFILES:
        _PROFILES[key] = plan_speed_profile(env.unwrapped.task.track)
    return OverheadCameraDriver(env, _PROFILES[key], overhead_camera(env, CAMERA_WIDTH, CAMERA_HEIGHT),
                                dt=env.unwrapped.dt, seed=seed)
