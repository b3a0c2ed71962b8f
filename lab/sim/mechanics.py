"""MuJoCo's kinematics and dynamics queries for controllers written above the simulator: the
mass matrix, site Jacobians and their time derivatives, bias forces, object velocities and
single physics steps, named for what they compute (``lab.sim`` is the one place that imports
``mujoco``; a domain's servo calls these).
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np


def copy_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """An independent copy of ``model`` (to edit: a controller's model of the plant)."""
    return copy.deepcopy(model)


def new_data(model: mujoco.MjModel) -> mujoco.MjData:
    return mujoco.MjData(model)


def update_constants(model: mujoco.MjModel) -> None:
    """Recompute the model's derived constants after editing masses, inertias or geometry."""
    mujoco.mj_setConst(model, mujoco.MjData(model))


def forward_dynamics_terms(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Positions and velocities stages at ``data.qpos``/``qvel``: kinematics, the mass matrix
    (``dense_mass_matrix``) and bias forces (``data.qfrc_bias``: gravity, Coriolis, centrifugal)."""
    mujoco.mj_fwdPosition(model, data)
    mujoco.mj_fwdVelocity(model, data)


def dense_mass_matrix(model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray) -> np.ndarray:
    """The joint-space inertia matrix (``nv x nv``) into ``out``."""
    mujoco.mj_fullM(model, data, out)
    return out


def site_jacobian(model: mujoco.MjModel, data: mujoco.MjData, site: int, jacp: np.ndarray, jacr: np.ndarray) -> None:
    """The site's translational and rotational Jacobians (``3 x nv`` each, world frame)."""
    mujoco.mj_jacSite(model, data, jacp, jacr, site)


def site_jacobian_dot(model: mujoco.MjModel, data: mujoco.MjData, site: int, jdp: np.ndarray, jdr: np.ndarray) -> None:
    """The time derivatives of ``site_jacobian`` (needs the velocity stage)."""
    mujoco.mj_jacDot(model, data, jdp, jdr, data.site_xpos[site], model.site_bodyid[site])


def site_velocity(model: mujoco.MjModel, data: mujoco.MjData, site: int) -> tuple[np.ndarray, np.ndarray]:
    """The site's (angular, linear) velocity in the world frame."""
    out = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, out, 0)
    return out[:3], out[3:]


def physics_step(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """One physics timestep with the current ``data.ctrl``."""
    mujoco.mj_step(model, data)


def forward(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Every stage at the current state (sensors and site poses refer to it afterwards)."""
    mujoco.mj_forward(model, data)


def camera_projection(model: mujoco.MjModel, data: mujoco.MjData, camera: str, width: int, height: int) -> np.ndarray:
    """The pinhole projection (3 x 4, OpenCV's convention: pixel (u, v) from the top-left
    pixel's centre, v down) of ``camera`` as MuJoCo renders a ``width x height`` frame of it:
    focal length from its ``fovy``, principal point at the frame's centre."""
    cam = model.camera(camera).id
    f = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cam]) / 2)
    K = np.array([[f, 0.0, width / 2 - 0.5], [0.0, f, height / 2 - 0.5], [0.0, 0.0, 1.0]])
    # MuJoCo's camera looks along its -z with y up; OpenCV's along +z with y down.
    R = np.diag([1.0, -1.0, -1.0]) @ data.cam_xmat[cam].reshape(3, 3).T
    t = -R @ data.cam_xpos[cam]
    return K @ np.hstack([R, t[:, None]])
