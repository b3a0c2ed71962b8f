"""The arm's command path: an operational-space servo that turns a commanded fingertip
acceleration into joint torques (001 §2.3: "Since we have an estimate of the inverse dynamics
and inverse kinematics of the arm, we can use the acceleration of the finger in Cartesian space
as command input").

At every physics step the servo asks for the commanded horizontal acceleration, holds the
fingertip's height and the hand's orientation by PD loops, and pulls the arm's spare degree of
freedom toward the home posture in the null space (Khatib 1987; the dynamically consistent
pseudo-inverse, damped):

    qdd* = J+ (a* - Jdot qdot) + (I - J+ J) qdd_posture,   tau = M qdd* + h,

with ``M`` from ``mj_fullM``, ``J`` and ``Jdot`` from ``mj_jacSite`` / ``mj_jacDot`` and ``h``
(gravity, Coriolis) from MuJoCo's bias forces, all computed on the servo's own *model* of the
arm, not the arm itself. Beyond ``SAFETY_RADIUS`` from home (past the task's workspace,
after a failed trial) a safety stop replaces the command by a pull back home. That model is deliberately wrong, as a real robot's is: each link's
mass is off by up to ``MASS_ERROR`` (fixed per robot by its seed), and it knows neither the
pole, nor the joints' damping, nor the actuators' 10 ms lag; every torque also carries
Gaussian noise. So the fingertip accelerates close to, not exactly at, the command. The
documented error, measured while balancing with a noisy command (``tests/domains/
test_arm_pole.py``): per axis, the acceleration realised over a control step is the command
scaled by 0.4-1.1 (the 10 ms lag takes part of a step's change into the next), offset by
under 1.5 m/s² (the unmodelled pole's weight and link masses, through the arm's coupling of
x and z; ~0.5-1.2 m/s² in x, ~0 in y) and scattered by under 1 m/s² rms.
"""

from __future__ import annotations

import numpy as np

from lab.domains.arm_pole import constants
from lab.sim import mechanics

_N_ARM = len(constants.ARM_JOINTS)  # the arm's joints lead qpos and qvel
_DAMPING = 1e-4  # of the task-space inverse: negligible within the workspace (smallest eigenvalue ~0.02)


class FingertipServo:
    """The operational-space servo of one robot.

    Args:
        model: the arm's compiled model (the real one; the servo copies it into its own model).
        robot_seed: draws this robot's mass errors.
        mass_error: the largest relative error of a link mass in the servo's model.
        torque_noise: the torque noise's standard deviation as a fraction of each joint's limit.
    """

    def __init__(self, model: object, robot_seed: int = 0, *, mass_error: float = constants.MASS_ERROR,
                 torque_noise: float = constants.TORQUE_NOISE):
        self.model = _servo_model(model, np.random.default_rng(robot_seed), mass_error)
        self.data = mechanics.new_data(self.model)
        self._site = self.model.site("fingertip").id
        self.limits = model.actuator_ctrlrange[:, 1].copy()
        self.torque_noise_std = torque_noise * self.limits
        self.home_posture = np.array(constants.HOME_POSTURE)
        self.home_height = constants.FINGERTIP_HOME[2]
        self._home_xy = np.array(constants.FINGERTIP_HOME[:2])
        self.safety_radius = constants.SAFETY_RADIUS
        # The hand's home orientation (finger up): a half turn about y from the model's zero posture.
        self.home_orientation = np.diag([-1.0, 1.0, -1.0])
        nv = self.model.nv
        self._M = np.zeros((nv, nv))
        self._jacp, self._jacr = np.zeros((3, nv)), np.zeros((3, nv))
        self._jdp, self._jdr = np.zeros((3, nv)), np.zeros((3, nv))
        self._gains = np.array([*constants.HEIGHT_GAINS, *constants.ORIENTATION_GAINS, *constants.POSTURE_GAINS])

    def torques(self, qpos: np.ndarray, qvel: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """The joint torques (before noise and limits) for the horizontal fingertip
        ``acceleration`` (m/s², 2) at the arm's state (``qpos``, ``qvel`` of the real model)."""
        model, data = self.model, self.data
        data.qpos[:] = qpos
        data.qvel[:] = qvel
        mechanics.forward_dynamics_terms(model, data)
        mechanics.dense_mass_matrix(model, data, self._M)
        mechanics.site_jacobian(model, data, self._site, self._jacp, self._jacr)
        mechanics.site_jacobian_dot(model, data, self._site, self._jdp, self._jdr)
        return _task_torques(self._M, self._jacp, self._jacr, self._jdp, self._jdr, data.qfrc_bias, qpos, qvel,
                             data.site_xmat[self._site], data.site_xpos[self._site], float(acceleration[0]),
                             float(acceleration[1]), self.home_posture, self._home_xy, self.home_height,
                             self.home_orientation, self.safety_radius, self._gains)

    def noisy(self, torques: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``torques`` with the servo's Gaussian torque noise (the actuators then clamp them)."""
        return torques + self.torque_noise_std * rng.standard_normal(torques.shape)


def _servo_model(model: object, rng: np.random.Generator, mass_error: float) -> object:
    """The servo's model of the arm: a copy with each arm link's mass and inertia scaled by
    U(1 - mass_error, 1 + mass_error), no joint damping and a pole of
    negligible mass (the servo does not know it holds one)."""
    servo = mechanics.copy_model(model)
    for body in ("shoulder", "forearm", "hand"):
        i = servo.body(body).id
        scale = rng.uniform(1 - mass_error, 1 + mass_error)
        servo.body_mass[i] *= scale
        servo.body_inertia[i] *= scale
    pole = servo.body("pole").id
    servo.body_mass[pole] = 1e-6
    servo.body_inertia[pole] = 1e-9
    servo.dof_damping[:] = 0.0
    mechanics.update_constants(servo)
    return servo


def _task_torques(M_full, jacp, jacr, jdp, jdr, bias, qpos, qvel, site_xmat, site_xpos, ax, ay, home_posture,
                  home_xy, home_height, home_orientation, safety_radius, gains):
    """The servo's law (module docstring) on the arm's block of MuJoCo's dense mass matrix,
    Jacobians and bias forces."""
    n = _N_ARM
    M = M_full[:n, :n]
    J = np.concatenate([jacp[:, :n], jacr[:, :n]])
    Jdot = np.concatenate([jdp[:, :n], jdr[:, :n]])
    q, qd = qpos[:n], qvel[:n]
    velocity = J @ qd
    R = site_xmat.reshape(3, 3)
    H = home_orientation
    # The orientation error as a rotation vector, 0.5 sum_i R_i x H_i (small-angle form).
    error = 0.5 * np.array([R[1] @ H[2] - R[2] @ H[1], R[2] @ H[0] - R[0] @ H[2], R[0] @ H[1] - R[1] @ H[0]])
    kp_z, kd_z, kp_r, kd_r, kp_n, kd_n = gains
    dx, dy = site_xpos[0] - home_xy[0], site_xpos[1] - home_xy[1]
    if dx * dx + dy * dy > safety_radius * safety_radius:
        # The safety stop: beyond its reach the fingertip is pulled back home, whatever the command.
        ax, ay = -kp_z * dx - kd_z * velocity[0], -kp_z * dy - kd_z * velocity[1]
    target = np.concatenate([(ax, ay, kp_z * (home_height - site_xpos[2]) - kd_z * velocity[2]),
                             kp_r * error - kd_r * velocity[3:]])
    M_inv_Jt = np.linalg.solve(M, J.T)
    # Damped (Levenberg-Marquardt) inverse of the task-space mobility: finite torques near a singularity.
    mobility = J @ M_inv_Jt
    mobility[np.diag_indices(6)] += _DAMPING
    posture = kp_n * (home_posture - q) - kd_n * qd
    task = np.linalg.solve(mobility, target - Jdot @ qd - J @ posture)
    return M @ (M_inv_Jt @ task + posture) + bias[:n]
