"""The moth's task: fly through the forest, steering by what it sees (000 §4.2, Fig. 3).

Action: the commanded rotation (rad/s, positive to the left), the torque meter's reading as
the arena calibrates it, saturated at ``TOP_YAW_RATE``; the arena turns the world through a
first-order yaw lag (``YAW_TIME_CONSTANT``, in the MJCF as inertia and damping). The moth flies
at ``FLIGHT_SPEED`` along its heading: at every frame the task sets the slides' velocities from
the heading, as the arena's renderer moves the viewpoint once per displayed frame.

Observation: the moth's view only (a ``Dict`` with the ``eye`` camera's frame, rendered with
the model's fog every control step at ``CONTROL_RATE_HZ``). State: ``x``, ``y`` (m from the
centre), ``heading`` (rad) and ``yaw_rate`` (rad/s). Reward: seconds flown (the step's
duration). The episode fails when the moth comes within its half wingspan of a trunk. ``info``
carries the position, heading, the nearest trunk and its distance.

``forest_seed`` names the forest (``lab.domains.moth.forest.plant``); reset seeds draw the
start heading in it.

Rendering the eye: trunks that cannot reach a pixel of it are hidden from the eye's renders:
those outside its field of view, and those wholly beyond the fog's end along the view axis
(fog depth is at most the distance, so they would be drawn in the fog's colour alone, over a
sky of that colour). A frame costs a fraction of a full render's, with the same pixels
(``tests/domains/test_moth.py`` compares them with full renders; ``lab bench moth-view``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lab.domains.moth import constants
from lab.domains.moth.forest import Forest, plant
from lab.domains.moth.physics import MothPhysics
from lab.envs import Camera, EnvConfig, MujocoEnv, Task


@dataclass(frozen=True)
class MothConfig(EnvConfig):
    """Arena settings; a trial of 000's "at least 30 s" is the default episode.

    ``forest_seed``: which forest (one seed, one forest). ``flight_speed``: m/s, fixed in a
    trial. ``start_heading_spread``: the start heading is U(-spread, spread) rad (pi: any).
    """

    control_rate_hz: float = constants.CONTROL_RATE_HZ
    episode_seconds: float = 30.0
    forest_seed: int = 0
    flight_speed: float = constants.FLIGHT_SPEED
    start_heading_spread: float = math.pi
    render_camera: str = constants.FOLLOW_CAMERA
    render_width: int = 480
    render_height: int = 480

    LIMITS = {"flight_speed": "positive", "start_heading_spread": "angle-spread", "forest_seed": "non-negative"}


class MothTask(Task):
    model_name = "moth_arena"
    config_class = MothConfig
    physics_class = MothPhysics
    observation_channels = (Camera(constants.EYE_CAMERA, *constants.EYE_FRAME, fog=True),)
    action_names = ("rotation",)
    action_units = ("rad/s",)
    state_names = ("x", "y", "heading", "yaw_rate")
    state_index = (0, 1, 2, 5)  # into [qpos (x, y, yaw), qvel (x, y, yaw)]
    wrapped_states = ("heading",)

    def __init__(self, config: MothConfig, physics: MothPhysics) -> None:
        super().__init__(config, physics)
        model = physics.model
        self.set_forest(plant(self.config.forest_seed))
        self._step_start: np.ndarray | None = None
        self._eye_id = model.camera(constants.EYE_CAMERA).id
        eye = next(c for c in self.observation_cameras if c.name == constants.EYE_CAMERA)
        half_width = math.atan(math.tan(math.radians(model.cam_fovy[self._eye_id] / 2)) * eye.width / eye.height)
        self._side_cos, self._side_sin = math.cos(half_width), math.sin(half_width)

    def set_forest(self, forest: Forest) -> None:
        """Fly in ``forest`` from now on (``TREE_COUNT`` trunks; the config's seed planted the
        first): the model's trunks move to it, and collisions and the eye's culling follow it."""
        self._trunk_ids = _place_trunks(self.physics.model, forest)
        self.physics.forest = forest

    @property
    def forest(self) -> Forest:
        """The forest flown in (the physics' own: its accessors measure against it)."""
        return self.physics.forest

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """At the ring's centre, heading U(-spread, spread), not turning."""
        spread = self.config.start_heading_spread
        return np.array([0.0, 0.0, rng.uniform(-spread, spread) if spread > 0 else 0.0, 0.0])

    def apply(self, action, physics: MothPhysics, advance, rng) -> None:
        # The frame's translation: the flight speed along the heading the frame starts with.
        qpos, qvel = physics.data.qpos, physics.data.qvel
        heading = float(qpos[2])
        qvel[0] = self.config.flight_speed * math.cos(heading)
        qvel[1] = self.config.flight_speed * math.sin(heading)
        self._step_start = qpos[:2].copy()  # the frame's straight path starts here (failed() sweeps it)
        advance(action)

    def render_camera(self, camera: Camera, physics: MothPhysics) -> np.ndarray:
        if camera.name != constants.EYE_CAMERA:
            return physics.render(camera)
        model, data = physics.model, physics.data
        axes = data.cam_xmat[self._eye_id].reshape(3, 3)
        right, forward = axes[:2, 0], -axes[:2, 2]  # a camera looks along its -z; its x is to the right
        offset = self.forest.xy - data.cam_xpos[self._eye_id][:2]
        depth, lateral = offset @ forward, offset @ right
        # The eye is level, so its side planes are vertical: a trunk whose axis lies farther than
        # its radius outside one (behind the eye too) cannot reach a pixel.
        outside = np.abs(lateral) * self._side_cos - depth * self._side_sin > self.forest.radius + _CULL_MARGIN
        fogged = depth - self.forest.radius > constants.FOG_END
        hidden = self._trunk_ids[outside | fogged]
        model.geom_group[hidden] = _HIDDEN_GROUP
        try:
            return physics.render(camera)
        finally:
            model.geom_group[hidden] = _TRUNK_GROUP

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        return self.dt

    def failed(self, state: np.ndarray) -> bool:
        """A trunk nearer than ``MOTH_RADIUS`` to the frame's path (a straight line: the
        translation is fixed within a frame), so a fast flight cannot jump a trunk."""
        start = self._step_start if self._step_start is not None else state[:2]
        return self.forest.path_clearance(start, state[:2]) < constants.MOTH_RADIUS

    def info(self, info: dict, physics: MothPhysics) -> None:
        x, y = float(info["state"][0]), float(info["state"][1])
        tree, clearance = self.forest.nearest(x, y)
        info.update(position=np.array([x, y]), heading=float(info["state"][2]), nearest_tree=tree,
                    tree_distance=clearance)


class MothFlight(MujocoEnv):
    """``lab/MothFlight-v0``: the tethered moth flies through the forest, seeing only its fogged view (``MothTask``).

    Boots & Fox's virtual flight arena (000, §4.2, Fig. 3): a tethered hawkmoth's yaw torque
    turns a rendered forest of 300 cylinders in a ring 3-25 m from the centre, at a fixed flight
    speed and visibility range. Every number is ours (``constants``; ``models/moth_arena/README.md``).

    ## Action space

    ``Box(-3.0, 3.0, (1,), float64)``, the actuator's control range:

    | Num | Action | Min | Max | Actuator (joint) | Unit |
    |-----|--------|-----|-----|------------------|------|
    | 0 | ``rotation``: commanded yaw rate, positive to the left | -3 | 3 | ``rotation`` (``yaw``) | rad/s |

    The torque meter's reading as the arena calibrates it; the world turns through a
    first-order lag of 0.1 s (``constants.YAW_TIME_CONSTANT``), so a held command of w rad/s
    settles at w rad/s. The moth translates at ``flight_speed`` along its heading.

    ## Observation space

    ``Dict`` with one camera channel:

    | Key | Space | Content |
    |-----|-------|---------|
    | ``eye`` | ``Box(0, 255, (32, 96, 3), uint8)`` | the moth's RGB view, 120 degrees across, drawn with the fog |

    A frame every control step (20 Hz), rendered from the noise-free physics; the fog runs from
    clear at 2 m to its colour at 6 m. The true state (``info["state"]``) is ``x``, ``y`` (m
    from the centre), ``heading`` (rad, wrapped to [-pi, pi)) and ``yaw_rate`` (rad/s).

    ## Rewards

    Seconds flown: the control period (0.05 s) for every step.

    ## Starting state

    At the ring's centre, not turning, heading ``U(-start_heading_spread, start_heading_spread)``
    (any direction by default), in the forest ``forest_seed`` plants
    (``lab.domains.moth.forest.plant``). ``reset(options={"state": s})`` starts from ``s``.

    ## Episode end

    Termination: the moth comes within 5 cm (half its wingspan, ``constants.MOTH_RADIUS``) of a
    trunk anywhere along the step's straight path. Truncation: after
    ``episode_seconds * control_rate_hz`` steps (600: 30 s, 000's "at least 30 s", at 20 Hz).
    ``info`` also holds ``position``, ``heading``, ``nearest_tree`` and ``tree_distance`` (m).

    ## Arguments

    The fields of ``MothConfig`` (and ``EnvConfig``), as keyword arguments:
    ``lab.make("lab/MothFlight-v0", episode_seconds=60)``.

    | Parameter | Default | Description |
    |-----------|---------|-------------|
    | ``control_rate_hz`` | 20.0 | frames per second; must divide the 200 Hz physics rate |
    | ``episode_seconds`` | 30.0 | trial length (s), which sets the time limit |
    | ``forest_seed`` | 0 | which forest (one seed, one forest) |
    | ``flight_speed`` | 1.0 | forward speed, fixed in a trial (m/s) |
    | ``start_heading_spread`` | pi | half-width of the uniform start heading (rad) |
    | ``actuator_noise_std`` | 0.0 | Gaussian noise on the commanded rotation (rad/s) |
    | ``disturbance_std`` | {} | unmeasured Gaussian forces per joint (``x``, ``y``: N; ``yaw``: N m) |
    | ``observation_delay`` | 0.0 | delay of the eye, in whole frames of ``round(delay * rate)`` |
    | ``render_camera`` | "above" | camera of ``render()`` (``above``, ``overhead`` or ``eye``) |
    | ``render_width``, ``render_height`` | 480, 480 | size of ``render()``'s frames (px) |

    ``sensor_noise_std`` has nothing to act on: the observation has no sensor group.

    ## Version history

    * v0: first version.
    """

    task_class = MothTask


_CULL_MARGIN = 0.05  # m: the trunks' facets and the rasteriser's pixel centres stay inside it
_TRUNK_GROUP = 0
_HIDDEN_GROUP = 5  # MuJoCo's default visual options draw groups 0-2 only


def _place_trunks(model, forest: Forest) -> np.ndarray:
    """Move the model's trunk geoms to ``forest`` (positions, radii, shades and bounding
    radii); their geom ids, in the forest's order."""
    if len(forest) != constants.TREE_COUNT:
        raise ValueError(f"forest has {len(forest)} trunks; the model has {constants.TREE_COUNT}")
    ids = np.array([model.geom(f"tree_{i:03d}").id for i in range(len(forest))])
    half_height = constants.TREE_HEIGHT / 2
    model.geom_pos[ids, :2] = forest.xy
    model.geom_size[ids, 0] = forest.radius
    model.geom_rbound[ids] = np.hypot(forest.radius, half_height)
    model.geom_rgba[ids, :3] = forest.shade[:, None]
    return ids
