"""The arm-held pole's task: balance the pole on the fingertip by accelerating the fingertip
(001 §2.3, Figs 5-6).

Action: the fingertip's commanded horizontal acceleration (m/s², x forward and y left, each
within ±``MAX_ACCELERATION``). The arm's servo (``lab.domains.arm_pole.servo``) turns it into
joint torques at every physics step, holding the fingertip's height and the hand's orientation,
inexactly by design. ``info["executed_action"]`` is the command the servo was given (the
command path's own input: what an observer of the controller knows); the fingertip's actual
acceleration over the step is ``info["fingertip_acceleration"]``, for analysis only.

Observation: the stereo vision's measurement of the two blobs' centres (world frame, m: low
blob then high, x y z each), ``vision_delay`` old (001: "about 120ms", 7 frames at 60 Hz), by
the ``fast`` or the ``rendered`` path (``lab.domains.arm_pole.vision``); a blob out of view
leaves the last measurement standing. ``vision.pole_coordinates`` turns it into (x, y,
theta_x, theta_y). State (true, undelayed): per horizontal axis (x, x_dot, theta_x,
theta_x_dot) and (y, y_dot, theta_y, theta_y_dot), the fingertip from its home and the pole's
tilts (``ArmPolePhysics``). Reward: seconds balanced (the step's duration). The episode fails
when a tilt passes ``fail_angle`` (the pole has dropped) or the fingertip leaves the
workspace (``workspace_radius`` from home).

The pole (length, mass) is the config's: the model's pole is resized when the env is made, as
001 balanced "a large variety of physically different poles". ``robot_seed`` fixes the
servo's model errors.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from lab.domains.arm_pole import constants, vision
from lab.domains.arm_pole.physics import ArmPolePhysics
from lab.domains.arm_pole.servo import FingertipServo
from lab.envs import Camera, EnvConfig, MujocoEnv, Sensors, Task
from lab.sim import mechanics

VISION_PATHS = ("fast", "rendered")


@dataclass(frozen=True)
class ArmPoleConfig(EnvConfig):
    """Arm-pole settings; the defaults' sources are in ``constants``.

    ``pole_length`` (m) and ``pole_mass`` (kg): the pole, a uniform rod, within
    ``constants.POLE_LENGTH_RANGE`` and ``POLE_MASS_RANGE``. ``robot_seed``: the servo's model
    errors (``mass_error``, the largest relative error of a link mass) and ``torque_noise`` (a
    fraction of each joint's limit). ``vision``: ``"fast"`` or ``"rendered"``; ``vision_delay``
    (s, whole frames of the control rate); ``pixel_noise`` (px, the fast path's).
    ``initial_angle_spread``: each tilt starts U(-spread, spread) rad, the rest at rest at home;
    at most ``fail_angle``, itself at most ``MAX_FAIL_ANGLE``. Of ``EnvConfig``'s generic noise,
    ``sensor_noise_std`` adds Gaussian noise (m) to a blob's measured centre and
    ``actuator_noise_std`` (one number, m/s²) to each commanded acceleration, before the command
    is clipped to the action space (so the executed command stays inside it);
    ``disturbance_std`` and ``observation_delay`` do not apply (the vision's delay is
    ``vision_delay``) and must stay unset.
    """

    control_rate_hz: float = constants.CONTROL_RATE_HZ
    episode_seconds: float = 60.0
    pole_length: float = constants.POLE_LENGTH
    pole_mass: float = constants.POLE_MASS
    robot_seed: int = 0
    mass_error: float = constants.MASS_ERROR
    torque_noise: float = constants.TORQUE_NOISE
    vision: str = "fast"
    vision_delay: float = constants.VISION_DELAY
    pixel_noise: float = constants.PIXEL_NOISE
    initial_angle_spread: float = 0.03
    fail_angle: float = constants.FAIL_ANGLE
    workspace_radius: float = constants.WORKSPACE_RADIUS
    render_camera: str = "outside"
    render_width: int = 640
    render_height: int = 480

    LIMITS = {"pole_length": "positive", "pole_mass": "positive", "robot_seed": "non-negative",
              "mass_error": "non-negative", "torque_noise": "non-negative", "vision_delay": "non-negative",
              "pixel_noise": "non-negative", "initial_angle_spread": "angle-spread", "fail_angle": "positive",
              "workspace_radius": "positive"}

    def __post_init__(self) -> None:
        super().__post_init__()
        name = type(self).__name__
        if self.vision not in VISION_PATHS:
            raise ValueError(f"{name}.vision must be one of {list(VISION_PATHS)}, got {self.vision!r}")
        for field, (low, high), unit in (("pole_length", constants.POLE_LENGTH_RANGE, "m"),
                                         ("pole_mass", constants.POLE_MASS_RANGE, "kg")):
            value = getattr(self, field)
            if not low <= value <= high:
                raise ValueError(f"{name}.{field} must be from {low} to {high} {unit} (constants.POLE_LENGTH_RANGE and "
                                 f"POLE_MASS_RANGE give the reasons), got {value!r}")
        if self.fail_angle > constants.MAX_FAIL_ANGLE:
            raise ValueError(f"{name}.fail_angle must be at most {constants.MAX_FAIL_ANGLE:.4f} rad (60 degrees: past "
                             f"it the pole lies nearly flat), got {self.fail_angle!r}")
        if self.initial_angle_spread > self.fail_angle:
            raise ValueError(f"{name}.initial_angle_spread must be at most fail_angle ({self.fail_angle:.4f} rad): a "
                             f"start tilted past it has dropped already; got {self.initial_angle_spread!r}")
        frames = self.vision_delay * self.control_rate_hz
        if self.vision_delay > self.episode_seconds or abs(frames - round(frames)) > 1e-6 * max(1.0, frames):
            raise ValueError(f"{name}.vision_delay must be a whole number of frames at {self.control_rate_hz:g} Hz and at "
                             f"most episode_seconds ({self.episode_seconds:g} s); got {self.vision_delay!r} s "
                             f"({frames:g} frames; e.g. {round(frames) / self.control_rate_hz!r} s is {round(frames)})")
        if self.mass_error >= 1:
            raise ValueError(f"{name}.mass_error must be below 1 (a relative error of a link mass), got {self.mass_error!r}")
        if self.disturbance_std or self.observation_delay != 0:
            raise ValueError(f"{name}.disturbance_std and observation_delay do not apply to the arm-pole (its "
                             "delay is vision_delay, its unmeasured noise the servo's torque_noise); leave them unset")
        if np.size(self.actuator_noise_std) != 1:
            raise ValueError(f"{name}.actuator_noise_std is one number (m/s², on each commanded acceleration), "
                             f"got {self.actuator_noise_std!r}")


class ArmPoleTask(Task):
    model_name = "arm_pole"
    config_class = ArmPoleConfig
    physics_class = ArmPolePhysics
    # The blobs' positions are what the vision measures (the task's observation is the delayed
    # measurement, not the sensors' readings; see observe).
    observation_channels = (
        Sensors("blobs", sensors=("blob_low_position", "blob_high_position"),
                labels=("blob_low_x", "blob_low_y", "blob_low_z", "blob_high_x", "blob_high_y", "blob_high_z"),
                units=("m",) * 6),
    )
    action_names = ("fingertip_acceleration_x", "fingertip_acceleration_y")
    action_units = ("m/s^2", "m/s^2")
    state_names = ("x", "x_dot", "theta_x", "theta_x_dot", "y", "y_dot", "theta_y", "theta_y_dot")
    # The state is Cartesian (ArmPolePhysics computes it; see state and qpos_qvel), not a pick
    # from [qpos, qvel]: these indices are not read.
    state_index = tuple(range(8))
    not_linearizable = ("the arm-pole's state is Cartesian; linearise the pole's model "
                        "(lab.domains.arm_pole.dynamics) instead")

    def __init__(self, config: ArmPoleConfig, physics: ArmPolePhysics) -> None:
        super().__init__(config, physics)
        cfg, model = self.config, physics.model
        _resize_pole(model, cfg.pole_length, cfg.pole_mass)
        self.servo = FingertipServo(model, cfg.robot_seed, mass_error=cfg.mass_error, torque_noise=cfg.torque_noise)
        limit = constants.MAX_ACCELERATION
        # The command path: the action is the fingertip's acceleration, not the actuators' torques.
        self._action_space = gym.spaces.Box(-limit, limit, shape=(2,), dtype=np.float64)
        self._commanded = np.zeros(2)
        self._acceleration = np.zeros(2)
        self.delay_frames = round(cfg.vision_delay * cfg.control_rate_hz)
        self._vision_line: deque[np.ndarray] = deque()
        self._projections: np.ndarray | None = None  # (eye, 3, 4)
        self._last_seen = np.full(6, np.nan)
        self.vision_lost = 0  # steps this episode at which a blob was out of view
        self._blob_sites = [model.site(b).id for b in vision.BLOBS]
        self._eyes = tuple(Camera(eye, *constants.EYE_FRAME) for eye in constants.EYES)
        self._command_noise = float(np.ravel(cfg.actuator_noise_std)[0])
        self._blob_noise = np.repeat([cfg.sensor_noise_std.get(f"{b}_position", 0.0) for b in vision.BLOBS], 3)

    def action_space(self, physics: ArmPolePhysics) -> gym.spaces.Box:
        return self._action_space

    # ------------------------------------------------------------- the task
    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """At home, at rest, each tilt U(-spread, spread)."""
        spread = self.config.initial_angle_spread
        tilts = rng.uniform(-spread, spread, size=2) if spread > 0 else np.zeros(2)
        return np.array([0.0, 0.0, tilts[0], 0.0, 0.0, 0.0, tilts[1], 0.0])

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        return self.dt

    def failed(self, state: np.ndarray) -> bool:
        return bool(max(abs(state[2]), abs(state[6])) > self.config.fail_angle
                    or math.hypot(state[0], state[4]) > self.config.workspace_radius)

    # ---------------------------------------------------------------- state
    def state(self, physics: ArmPolePhysics) -> list[float]:
        p, v = physics.fingertip_position(), physics.fingertip_velocity()
        (tx, ty), (rx, ry) = physics.pole_tilts()
        return [float(p[0]), float(v[0]), float(tx), float(rx), float(p[1]), float(v[1]), float(ty), float(ry)]

    def qpos_qvel(self, state: np.ndarray, physics: ArmPolePhysics) -> tuple[np.ndarray, np.ndarray]:
        """The joint positions and velocities of task state ``state``: the arm by inverse
        kinematics (fingertip at home height, hand at its home orientation), the pole's
        joints from its tilts."""
        if max(abs(state[2]), abs(state[6])) > self.config.fail_angle:
            raise ValueError(f"state tilts the pole {max(abs(state[2]), abs(state[6])):.3f} rad, past the fail angle "
                             f"({self.config.fail_angle:.3f} rad): it has dropped already")
        if math.hypot(state[0], state[4]) > self.config.workspace_radius:
            raise ValueError(f"state puts the fingertip {math.hypot(state[0], state[4]):.3f} m from home, outside "
                             f"the workspace ({self.config.workspace_radius} m)")
        qpos, qvel = _inverse_kinematics(physics.model, self.servo, state[0], state[4], state[1], state[5])
        a, b = _pole_joint_angles(state[2], state[6])
        da, db = _pole_joint_rates(a, b, state[3], state[7])
        qpos[7:9], qvel[7:9] = (a, b), (da, db)
        return qpos, qvel

    # --------------------------------------------------------- command path
    def apply(self, action: np.ndarray, physics: ArmPolePhysics, advance, rng: np.random.Generator) -> None:
        """One control step: the servo at every physics step, then the cameras' frame."""
        simulation = physics.simulation
        model, data = physics.model, physics.data
        command = action
        if self._command_noise:  # the noise, then the clip: the executed command stays in the action space
            command = command + self._command_noise * rng.standard_normal(2)
        command = np.clip(command, self._action_space.low, self._action_space.high)
        noise = self.servo.torque_noise_std * rng.standard_normal((simulation.n_substeps, model.nu))
        velocity_before = physics.fingertip_velocity()[:2]
        self.servo.drive(model, data, command, noise)
        simulation.check_divergence()
        self._commanded = command
        self._acceleration = (physics.fingertip_velocity()[:2] - velocity_before) / self.dt
        self._vision_line.append(self._see(physics, rng))
        self._vision_line.popleft()

    # ---------------------------------------------------------------- vision
    def _see(self, physics: ArmPolePhysics, rng: np.random.Generator) -> np.ndarray:
        """This frame's measurement of both blobs' centres (6), or the last one if a blob is out of view."""
        data = physics.data
        if self._projections is None:  # the eyes are fixed: their projections once
            width, height = constants.EYE_FRAME
            self._projections = np.array([mechanics.camera_projection(physics.model, data, eye, width, height)
                                          for eye in constants.EYES])
        P_left, P_right = self._projections
        if self.config.vision == "fast":  # both eyes at once: pixels (eye, blob, uv)
            width, height = constants.EYE_FRAME
            pixels = vision.rounded_noisy_pixels(vision.project(self._projections, data.site_xpos[self._blob_sites]),
                                                 rng, self.config.pixel_noise)
            pixels[~vision.in_frame(pixels, width, height)] = np.nan
        else:
            pixels = [vision.track_blobs(physics.render(eye)) for eye in self._eyes]
        blobs = vision.triangulate(P_left, P_right, *pixels).reshape(6)
        if self._blob_noise.any():
            blobs = blobs + self._blob_noise * rng.standard_normal(6)
        if not np.all(np.isfinite(blobs)):
            self.vision_lost += 1
            return self._last_seen.copy()
        self._last_seen = blobs
        return blobs

    def observe(self, physics: ArmPolePhysics, read_sensors, rng: np.random.Generator) -> np.ndarray:
        """The vision's measurement ``delay_frames`` old (the blob sensors are not read)."""
        if not self._vision_line:  # after a reset: the world existed before t = 0
            seen = self._see(physics, rng)
            if not np.all(np.isfinite(seen)):
                raise ValueError(f"at the start state {np.round(self.state(physics), 4).tolist()} a blob is out of an "
                                 "eye's frame: the vision has nothing to measure (a shorter pole, or a start nearer home)")
            self._vision_line.extend(seen.copy() for _ in range(self.delay_frames + 1))
        return self._vision_line[0].copy()

    # ----------------------------------------------------------------- reset
    def before_reset(self, physics: ArmPolePhysics) -> None:
        self._vision_line.clear()
        self._last_seen = np.full(6, np.nan)
        self.vision_lost = 0
        self._commanded = np.zeros(2)
        self._acceleration = np.zeros(2)

    def after_reset(self, physics: ArmPolePhysics) -> None:
        # The arm was held before t = 0: its actuators start at the servo's holding torques.
        data = physics.data
        low, high = physics.model.actuator_ctrlrange.T
        data.act[:] = np.clip(self.servo.torques(data.qpos, data.qvel, np.zeros(2)), low, high)

    def info(self, info: dict, physics: ArmPolePhysics) -> None:
        info["joint_torques"] = info["executed_action"]
        info["executed_action"] = self._commanded.copy()
        info["fingertip_acceleration"] = self._acceleration.copy()
        info["vision_lost"] = self.vision_lost


class ArmPoleBalance(MujocoEnv):
    """``lab/ArmPole-v0``: balance the pole on the arm's fingertip, seeing it through delayed
    stereo vision (``ArmPoleTask``).

    Schaal's pole balancing on an anthropomorphic arm (001, §2.3, Figs 5-6): a 7-DoF arm holds
    a pole on its fingertip; two cameras see two colour blobs on the pole at 60 Hz, about 120 ms
    late; the command is the fingertip's acceleration, executed inexactly. The arm, eyes and
    servo are ours (``constants``; ``models/arm_pole/README.md``).

    ## Action space

    ``Box(-20.0, 20.0, (2,), float64)``, the task's own (``constants.MAX_ACCELERATION``), not
    the actuators' torques:

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | ``fingertip_acceleration_x``: forward | -20 | 20 | m/s^2 |
    | 1 | ``fingertip_acceleration_y``: to the left | -20 | 20 | m/s^2 |

    The servo (``lab.domains.arm_pole.servo``) turns it into joint torques at every physics step,
    holding the fingertip's height and the hand's orientation, with a model of the arm that is
    off by up to ``mass_error`` and torques carrying ``torque_noise``. ``info["executed_action"]``
    is the command given to the servo (after ``actuator_noise_std``, clipped to the range);
    ``info["joint_torques"]`` the actuators' controls; ``info["fingertip_acceleration"]`` the
    acceleration achieved, for analysis only.

    ## Observation space

    ``Box(-inf, inf, (6,), float64)``, the stereo vision's measurement of the blobs' centres in
    the world frame, ``vision_delay`` old (7 frames):

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0-2 | ``blob_low_x``, ``blob_low_y``, ``blob_low_z``: the lower blob | m |
    | 3-5 | ``blob_high_x``, ``blob_high_y``, ``blob_high_z``: the upper blob | m |

    The ``fast`` path projects the blobs into both 640x480 eyes, adds ``pixel_noise`` and rounds;
    the ``rendered`` path finds them in rendered frames. A blob out of an eye's view leaves the
    last measurement standing (``info["vision_lost"]`` counts those steps).
    ``vision.pole_coordinates`` turns a measurement into (x, y, theta_x, theta_y). The true
    state (``info["state"]``) is per axis the fingertip from its home and the pole's tilt:
    ``x``, ``x_dot``, ``theta_x``, ``theta_x_dot``, ``y``, ``y_dot``, ``theta_y``, ``theta_y_dot``.

    ## Rewards

    Seconds balanced: the control period (1/60 s) for every step.

    ## Starting state

    The arm at home and at rest, each tilt ``U(-initial_angle_spread, initial_angle_spread)``
    (0.03 rad). ``reset(options={"state": s})`` starts from ``s`` by inverse kinematics.

    ## Episode end

    Termination: a tilt passes ``fail_angle`` (30 degrees: the pole has dropped) or the
    fingertip is more than ``workspace_radius`` (0.3 m) from home. Truncation: after
    ``episode_seconds * control_rate_hz`` steps (3600: 001's 60 s trials at 60 Hz).

    ## Arguments

    The fields of ``ArmPoleConfig`` (and ``EnvConfig``), as keyword arguments:
    ``lab.make("lab/ArmPole-v0", episode_seconds=30)``. The pole is resized when the env is made.

    | Parameter | Default | Description |
    |-----------|---------|-------------|
    | ``control_rate_hz`` | 60.0 | steps and camera frames per second (001) |
    | ``episode_seconds`` | 60.0 | trial length (s), which sets the time limit |
    | ``pole_length`` | 1.0 | the pole, a uniform rod, 0.2 to 1.25 (m) |
    | ``pole_mass`` | 0.2 | its mass, 0.01 to 1.0 (kg) |
    | ``robot_seed`` | 0 | fixes the servo's model errors |
    | ``mass_error`` | 0.15 | largest relative error of a link mass in the servo's model |
    | ``torque_noise`` | 0.01 | Gaussian torque noise, as a fraction of each joint's limit |
    | ``vision`` | "fast" | ``"fast"`` or ``"rendered"`` |
    | ``vision_delay`` | 0.1167 (7/60) | measurement delay, whole frames (s; 001: "about 120ms") |
    | ``pixel_noise`` | 0.15 | the fast path's centroid noise (px) |
    | ``initial_angle_spread`` | 0.03 | half-width of the uniform start tilts, at most ``fail_angle`` (rad) |
    | ``fail_angle`` | 0.5236 (30 degrees) | tilt that ends the episode, at most 60 degrees (rad) |
    | ``workspace_radius`` | 0.3 | fingertip distance from home that ends the episode (m) |
    | ``sensor_noise_std`` | {} | noise on a measured blob centre (``blob_low_position``, ``blob_high_position``; m) |
    | ``actuator_noise_std`` | 0.0 | Gaussian noise on each commanded acceleration, one number (m/s^2) |
    | ``render_camera`` | "outside" | camera of ``render()`` (also ``side``, ``left_eye``, ``right_eye``) |
    | ``render_width``, ``render_height`` | 640, 480 | size of ``render()``'s frames (px) |

    ``disturbance_std`` and ``observation_delay`` do not apply (the delay is ``vision_delay``,
    the unmeasured noise ``torque_noise``) and must stay unset.

    ## Version history

    * v0: first version.
    """

    task_class = ArmPoleTask


def _resize_pole(model, length: float, mass: float) -> None:
    """Make the model's pole a uniform rod of ``length`` and ``mass``, its blobs at their fractions."""
    radius = constants.POLE_RADIUS
    body = model.body("pole").id
    model.body_mass[body] = mass
    model.body_ipos[body] = (0.0, 0.0, length / 2)
    transverse = mass * length**2 / 12 + mass * radius**2 / 4
    model.body_inertia[body] = (transverse, transverse, mass * radius**2 / 2)
    pole = model.geom("pole").id
    model.geom_pos[pole] = (0.0, 0.0, length / 2)
    model.geom_size[pole, 1] = length / 2
    model.geom_rbound[pole] = length / 2 + radius
    for blob, fraction in zip(vision.BLOBS, constants.BLOB_FRACTIONS):
        model.geom_pos[model.geom(blob).id] = (0.0, 0.0, fraction * length)
        model.site_pos[model.site(blob).id] = (0.0, 0.0, fraction * length)
    model.site_pos[model.site("pole_top").id] = (0.0, 0.0, length)
    mechanics.update_constants(model)


def _inverse_kinematics(model, servo: FingertipServo, x: float, y: float, vx: float, vy: float):
    """Arm joint positions putting the fingertip at (x, y) from home at home height with the
    hand at home orientation (Newton steps from the home posture), and joint velocities giving
    the fingertip velocity (vx, vy, 0) without turning the hand (the least-norm solution)."""
    data = mechanics.new_data(model)
    qpos = np.array(model.key("home").qpos)
    target = np.asarray(constants.FINGERTIP_HOME) + (x, y, 0.0)
    site = model.site("fingertip").id
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    arm = len(constants.ARM_JOINTS)
    for _ in range(100):
        data.qpos[:] = qpos
        mechanics.forward_dynamics_terms(model, data)
        R = data.site_xmat[site].reshape(3, 3)
        error = np.concatenate([target - data.site_xpos[site],
                                0.5 * sum(np.cross(R[:, i], servo.home_orientation[:, i]) for i in range(3))])
        mechanics.site_jacobian(model, data, site, jacp, jacr)
        J = np.vstack([jacp[:, :arm], jacr[:, :arm]])
        if np.abs(error).max() < 1e-10:
            break
        qpos[:arm] += np.linalg.pinv(J) @ error
    else:
        raise ValueError(f"no arm posture puts the fingertip at ({x:.3f}, {y:.3f}) m from home")
    qvel = np.zeros(model.nv)
    qvel[:arm] = np.linalg.pinv(J) @ np.array([vx, vy, 0.0, 0.0, 0.0, 0.0])
    return qpos, qvel


def _pole_joint_angles(theta_x: float, theta_y: float) -> tuple[float, float]:
    """The pole joints' angles (about y, then about the turned -x) giving tilts (theta_x,
    theta_y): the axis is (cos b sin a, sin b, cos b cos a), so a = theta_x and
    tan b = tan(theta_y) cos a."""
    return theta_x, math.atan(math.tan(theta_y) * math.cos(theta_x))


def _pole_joint_rates(a: float, b: float, rate_x: float, rate_y: float) -> tuple[float, float]:
    """Joint rates giving tilt rates (rate_x, rate_y) at joint angles (a, b): theta_x = a,
    theta_y = atan2(sin b, cos b cos a), inverted through its partial derivatives."""
    denominator = math.sin(b) ** 2 + (math.cos(b) * math.cos(a)) ** 2
    d_da = math.sin(b) * math.cos(b) * math.sin(a) / denominator
    d_db = math.cos(a) / denominator
    return rate_x, (rate_y - d_da * rate_x) / d_db
