"""Named accessors of the slotcar's true (noise-free) physics, dm_control style
(``env.unwrapped.physics``)."""

from __future__ import annotations

import math

import numpy as np

from lab.angles import wrap_float
from lab.domains.slotcar import constants
from lab.domains.slotcar.track import Track
from lab.envs import Physics


JOINTS = ("x", "y", "z", "yaw", "roll", "pitch", "axle")  # the model's joints: the state's coordinates


def _joint_accessor(joint: str, field: str):
    def accessor(self) -> float:
        return float(getattr(self.data.joint(joint), field)[0])

    accessor.__name__ = f"{joint}_{'position' if field == 'qpos' else 'velocity'}"
    accessor.__doc__ = f"Joint ``{joint}``'s {'position' if field == 'qpos' else 'velocity'} (m or rad, per second for a velocity)."
    return accessor


class SlotcarPhysics(Physics):
    """The slotcar's physics: one accessor per joint position and velocity (``yaw_position``,
    ``axle_velocity`` ...) and the car's place on the track."""

    track: Track = constants.TRACK
    # The accessor of each task-state coordinate, in ``state_names`` order.
    state_accessors = tuple(f"{j}_position" for j in JOINTS) + tuple(f"{j}_velocity" for j in JOINTS)

    def guide_position(self) -> np.ndarray:
        """World position (m) of the guide pin's tip, in the slot while the car is slotted."""
        return self.data.site("guide_tip").xpos.copy()

    def marker_position(self) -> np.ndarray:
        """World position (m) of the roof marker the overhead camera tracks."""
        return self.data.site("marker").xpos.copy()

    def _guide_on_track(self) -> tuple[float, float]:
        x, y, _ = self.data.site("guide_tip").xpos.tolist()
        return self.track.nearest(x, y)

    def arc_position(self) -> float:
        """Where along the lap the guide is (m from the start line, in [0, track length))."""
        return self._guide_on_track()[0]

    def lateral_offset(self) -> float:
        """The guide's distance to the left of the slot's centreline (m)."""
        return self._guide_on_track()[1]

    def yaw_rate(self) -> float:
        """The car body's angular velocity about the vertical (rad/s)."""
        return float(self.data.body("car").cvel[2])

    def velocity(self) -> np.ndarray:
        """World velocity (m/s, x and y) of the car body's frame origin (the guide)."""
        data = self.data
        return np.array([data.joint("x").qvel[0], data.joint("y").qvel[0]])

    def speed(self) -> float:
        """Ground speed of the guide (m/s)."""
        return float(np.hypot(*self.velocity()))

    def drift_angle(self) -> float:
        """The car's heading relative to the slot's at the guide (rad, > 0 nose left): how far the
        tail has swung out."""
        return wrap_float(self.yaw_position() - self.track.heading(self.arc_position()))

    def slip_angle(self) -> float:
        """Angle between the car's heading and the velocity of its chassis' centre (rad)."""
        data = self.data
        yaw = self.yaw_position()
        # The body frame's origin (the guide) moves at (x_dot, y_dot); the chassis centre adds
        # the yaw rate times its lever arm (roll and pitch stay small on a slotted car).
        rate = float(data.joint("yaw").qvel[0])
        offset = data.geom("chassis").xpos[:2] - data.body("car").xpos[:2]
        v = self.velocity() + rate * np.array([-offset[1], offset[0]])
        if np.hypot(*v) < 1e-3:
            return 0.0
        return wrap_float(math.atan2(v[1], v[0]) - yaw)

    def deslotted(self) -> bool:
        """True once the guide has left the slot: lifted above the surface, pushed past a wall,
        or swivelled beyond its stop (``constants.GUIDE_SWIVEL_LIMIT``)."""
        x, y, z = self.data.site("guide_tip").xpos.tolist()
        if z > 0.0:
            return True
        s, lateral = self.track.nearest(x, y)
        if abs(lateral) > constants.SLOT_HALF_WIDTH + constants.WALL_RADIUS:
            return True
        return abs(wrap_float(self.yaw_position() - self.track.heading(s))) > constants.GUIDE_SWIVEL_LIMIT


for _joint in JOINTS:  # x_position, x_velocity, ..., axle_velocity
    for _field in ("qpos", "qvel"):
        _accessor = _joint_accessor(_joint, _field)
        setattr(SlotcarPhysics, _accessor.__name__, _accessor)


class OverheadCamera:
    """The overhead camera's pinhole projection (the MJCF camera ``constants.OVERHEAD_CAMERA``,
    looking straight down): world points to pixel coordinates of a ``width`` × ``height`` frame
    (u to the right, v down, origin at the top-left pixel's corner, as OpenCV counts), and
    back onto a horizontal plane."""

    def __init__(self, position, fovy_degrees: float, width: int, height: int):
        self.position = np.asarray(position, dtype=np.float64)
        self.width, self.height = int(width), int(height)
        self.focal = (self.height / 2) / math.tan(math.radians(fovy_degrees) / 2)  # pixels

    def pixels(self, points) -> np.ndarray:
        """``(..., 2)`` pixel coordinates of world ``(..., 3)`` points below the camera."""
        p = np.asarray(points, dtype=np.float64) - self.position
        depth = -p[..., 2]
        return np.stack([self.width / 2 + self.focal * p[..., 0] / depth,
                         self.height / 2 - self.focal * p[..., 1] / depth], axis=-1)

    def ground_point(self, pixels, z: float) -> np.ndarray:
        """``(..., 2)`` world x, y of the points at height ``z`` that appear at ``pixels``."""
        pixels = np.asarray(pixels, dtype=np.float64)
        depth = self.position[2] - z
        return np.stack([self.position[0] + (pixels[..., 0] - self.width / 2) * depth / self.focal,
                         self.position[1] - (pixels[..., 1] - self.height / 2) * depth / self.focal], axis=-1)


def overhead_camera(env, width: int, height: int) -> OverheadCamera:
    """The projection of ``env``'s overhead camera for frames of ``width`` × ``height``."""
    camera = env.unwrapped.physics.model.cam(constants.OVERHEAD_CAMERA)  # fixed in the world body
    if camera.bodyid[0] != 0 or not np.allclose(camera.quat, [1.0, 0.0, 0.0, 0.0]):
        raise ValueError(f"camera {constants.OVERHEAD_CAMERA!r} must be fixed in the world, looking straight down "
                         "with image x along world x")
    return OverheadCamera(camera.pos.copy(), float(camera.fovy[0]), width, height)
