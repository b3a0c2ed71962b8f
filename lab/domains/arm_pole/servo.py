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

The servo runs at every physics step, so it is compiled (numba): one call of
:meth:`FingertipServo.drive` runs a control step's physics steps, the servo's MuJoCo calls
(``lab.sim.native``'s bindings of the C functions ``lab.sim.mechanics`` calls from Python) and
its law, without returning to Python. The law's linear algebra is written out (Cholesky
solves of the symmetric positive-definite mass matrix and task-space mobility), so it agrees
with a NumPy statement of the same equations to rounding, not bit for bit
(``tests/domains/test_arm_pole.py``).
"""

from __future__ import annotations

import numpy as np
from numba import carray, njit

from lab.domains.arm_pole import constants
from lab.sim import mechanics
from lab.sim.native import (mj_forward, mj_fullM, mj_fwdPosition, mj_fwdVelocity, mj_jacDot, mj_jacSite, mj_step, pointer,
                            struct_address)

N_ARM = len(constants.ARM_JOINTS)  # the arm's joints lead qpos and qvel, and drive its actuators
_DAMPING = 1e-4  # of the task-space inverse: negligible within the workspace (smallest eigenvalue ~0.02)

# The servo's int64 descriptor: addresses in its own MjModel and MjData and its buffers, then ids and sizes.
(_MODEL, _DATA, _QPOS, _QVEL, _BIAS, _SITE_XPOS, _SITE_XMAT, _M, _JACP, _JACR, _JDP, _JDR, _SITE, _BODY, _NQ,
 _NV) = range(16)
# Its float64 parameters: the gains (height, orientation, posture; each kp then kd), the safety
# radius, the home height and (x, y), the damping, the home orientation (3 x 3, row-major) and posture.
(_KP_Z, _KD_Z, _KP_R, _KD_R, _KP_N, _KD_N, _SAFETY_RADIUS, _HOME_Z, _HOME_X, _HOME_Y, _DAMP) = range(11)
_ORIENTATION = 11
_POSTURE = _ORIENTATION + 9
# The real arm's descriptor for drive(): its MjModel, MjData, qpos, qvel and ctrl, nq, nv.
(_ARM_MODEL, _ARM_DATA, _ARM_QPOS, _ARM_QVEL, _ARM_CTRL, _ARM_NQ, _ARM_NV) = range(7)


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
        if model.nu != N_ARM:
            raise ValueError(f"the servo drives {N_ARM} arm actuators; the model has {model.nu}")
        self.model = _servo_model(model, np.random.default_rng(robot_seed), mass_error)
        self.data = mechanics.new_data(self.model)
        site = self.model.site("fingertip").id
        self.limits = model.actuator_ctrlrange[:, 1].copy()
        self.torque_noise_std = torque_noise * self.limits
        self.home_posture = np.array(constants.HOME_POSTURE)
        self.home_height = constants.FINGERTIP_HOME[2]
        self.safety_radius = constants.SAFETY_RADIUS
        # The hand's home orientation (finger up): a half turn about y from the model's zero posture.
        self.home_orientation = np.diag([-1.0, 1.0, -1.0])
        nv, data = self.model.nv, self.data
        # The buffers MuJoCo writes into, and the descriptor giving the compiled code their addresses.
        self._buffers = (np.zeros((nv, nv)), np.zeros((3, nv)), np.zeros((3, nv)), np.zeros((3, nv)), np.zeros((3, nv)))
        self._descriptor = np.array([
            struct_address(self.model), struct_address(data), data.qpos.ctypes.data, data.qvel.ctypes.data,
            data.qfrc_bias.ctypes.data, data.site_xpos[site].ctypes.data, data.site_xmat[site].ctypes.data,
            *(b.ctypes.data for b in self._buffers), site, self.model.site_bodyid[site], self.model.nq, nv],
            dtype=np.int64)
        self._params = np.array([*constants.HEIGHT_GAINS, *constants.ORIENTATION_GAINS, *constants.POSTURE_GAINS,
                                 self.safety_radius, self.home_height, *constants.FINGERTIP_HOME[:2], _DAMPING,
                                 *self.home_orientation.ravel(), *self.home_posture], dtype=np.float64)
        self._arm: tuple[object, np.ndarray] | None = None  # the real MjData drive() last ran, and its descriptor

    def torques(self, qpos: np.ndarray, qvel: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """The joint torques (before noise and limits) for the horizontal fingertip
        ``acceleration`` (m/s², 2) at the arm's state (``qpos``, ``qvel`` of the real model)."""
        out = np.empty(N_ARM)
        _servo_torques(self._descriptor, self._params, np.ascontiguousarray(qpos, dtype=np.float64),
                       np.ascontiguousarray(qvel, dtype=np.float64), float(acceleration[0]), float(acceleration[1]),
                       out)
        return out

    def drive(self, model: object, data: object, acceleration: np.ndarray, noise: np.ndarray) -> None:
        """One control step of the real arm (``model``, ``data``): at each of its physics steps
        the servo's torques for the commanded ``acceleration`` (2) plus that step's row of
        ``noise`` (n_substeps, nu) into ``ctrl``, then ``mj_step``; then ``mj_forward``, so the
        data's derived quantities are the final state's."""
        if self._arm is None or self._arm[0] is not data:
            arm = np.array([struct_address(model), struct_address(data), data.qpos.ctypes.data, data.qvel.ctypes.data,
                            data.ctrl.ctypes.data, model.nq, model.nv], dtype=np.int64)
            self._arm = (data, arm)  # holds the data: its addresses stay valid while the descriptor lives
        _drive(self._descriptor, self._params, self._arm[1], np.ascontiguousarray(acceleration, dtype=np.float64),
               np.ascontiguousarray(noise, dtype=np.float64))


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


@njit(cache=True)
def _drive(servo, params, arm, acceleration, noise):
    """:meth:`FingertipServo.drive` (``arm``: the real arm's descriptor)."""
    nq, nv, nu = arm[_ARM_NQ], arm[_ARM_NV], noise.shape[1]
    qpos = carray(pointer(arm[_ARM_QPOS]), (nq,), dtype=np.float64)
    qvel = carray(pointer(arm[_ARM_QVEL]), (nv,), dtype=np.float64)
    ctrl = carray(pointer(arm[_ARM_CTRL]), (nu,), dtype=np.float64)
    m, d = pointer(arm[_ARM_MODEL]), pointer(arm[_ARM_DATA])
    tau = np.empty(N_ARM)
    for k in range(noise.shape[0]):
        _servo_torques(servo, params, qpos, qvel, acceleration[0], acceleration[1], tau)
        for i in range(nu):
            ctrl[i] = tau[i] + noise[k, i]
        mj_step(m, d)
    mj_forward(m, d)


@njit(cache=True)
def _servo_torques(servo, params, qpos, qvel, ax, ay, tau):
    """The servo's torques into ``tau`` (N_ARM) at the real arm's ``qpos``, ``qvel``: its own
    model's terms at that state (the calls ``mechanics.forward_dynamics_terms``,
    ``dense_mass_matrix``, ``site_jacobian`` and ``site_jacobian_dot`` make), then its law."""
    nq, nv = servo[_NQ], servo[_NV]
    servo_qpos = carray(pointer(servo[_QPOS]), (nq,), dtype=np.float64)
    servo_qvel = carray(pointer(servo[_QVEL]), (nv,), dtype=np.float64)
    for i in range(nq):
        servo_qpos[i] = qpos[i]
    for i in range(nv):
        servo_qvel[i] = qvel[i]
    m, d = pointer(servo[_MODEL]), pointer(servo[_DATA])
    mj_fwdPosition(m, d)
    mj_fwdVelocity(m, d)
    mj_fullM(m, d, pointer(servo[_M]))
    mj_jacSite(m, d, pointer(servo[_JACP]), pointer(servo[_JACR]), np.int32(servo[_SITE]))
    mj_jacDot(m, d, pointer(servo[_JDP]), pointer(servo[_JDR]), pointer(servo[_SITE_XPOS]), np.int32(servo[_BODY]))
    _law(carray(pointer(servo[_M]), (nv, nv), dtype=np.float64), carray(pointer(servo[_JACP]), (3, nv), dtype=np.float64),
         carray(pointer(servo[_JACR]), (3, nv), dtype=np.float64), carray(pointer(servo[_JDP]), (3, nv), dtype=np.float64),
         carray(pointer(servo[_JDR]), (3, nv), dtype=np.float64), carray(pointer(servo[_BIAS]), (nv,), dtype=np.float64),
         qpos, qvel, carray(pointer(servo[_SITE_XMAT]), (9,), dtype=np.float64),
         carray(pointer(servo[_SITE_XPOS]), (3,), dtype=np.float64), ax, ay, params, tau)


@njit(cache=True)
def _law(M_full, jacp, jacr, jdp, jdr, bias, qpos, qvel, R, site_xpos, ax, ay, params, tau):
    """The servo's law (module docstring) on the arm's block of MuJoCo's dense mass matrix,
    Jacobians and bias forces, into ``tau``; ``R``: the fingertip's frame, row-major."""
    n = N_ARM
    J = np.empty((6, n))
    Jdot = np.empty((6, n))
    for i in range(3):
        for j in range(n):
            J[i, j], J[i + 3, j] = jacp[i, j], jacr[i, j]
            Jdot[i, j], Jdot[i + 3, j] = jdp[i, j], jdr[i, j]
    velocity = np.zeros(6)
    bias_rate = np.zeros(6)  # Jdot qdot
    for i in range(6):
        for j in range(n):
            velocity[i] += J[i, j] * qvel[j]
            bias_rate[i] += Jdot[i, j] * qvel[j]
    # The orientation error as a rotation vector, 0.5 sum_i R_i x H_i (small-angle form), with
    # R_i and H_i the rows of the hand's frame and of its home orientation.
    H = params[_ORIENTATION:_ORIENTATION + 9]
    error = np.empty(3)
    for c, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
        error[c] = 0.5 * (R[3 * a] * H[3 * b] + R[3 * a + 1] * H[3 * b + 1] + R[3 * a + 2] * H[3 * b + 2]
                          - R[3 * b] * H[3 * a] - R[3 * b + 1] * H[3 * a + 1] - R[3 * b + 2] * H[3 * a + 2])
    kp_z, kd_z, kp_r, kd_r = params[_KP_Z], params[_KD_Z], params[_KP_R], params[_KD_R]
    dx, dy = site_xpos[0] - params[_HOME_X], site_xpos[1] - params[_HOME_Y]
    radius = params[_SAFETY_RADIUS]
    if dx * dx + dy * dy > radius * radius:
        # The safety stop: beyond its reach the fingertip is pulled back home, whatever the command.
        ax, ay = -kp_z * dx - kd_z * velocity[0], -kp_z * dy - kd_z * velocity[1]
    target = np.empty(6)
    target[0], target[1] = ax, ay
    target[2] = kp_z * (params[_HOME_Z] - site_xpos[2]) - kd_z * velocity[2]
    for i in range(3):
        target[3 + i] = kp_r * error[i] - kd_r * velocity[3 + i]
    posture = np.empty(n)
    for j in range(n):
        posture[j] = params[_KP_N] * (params[_POSTURE + j] - qpos[j]) - params[_KD_N] * qvel[j]
    # M^-1 J^T, through M's Cholesky factor (M is the arm's symmetric positive-definite block).
    L = np.empty((n, n))
    _cholesky(M_full, n, L)
    M_inv_Jt = np.empty((n, 6))
    column = np.empty(n)
    for c in range(6):
        for j in range(n):
            column[j] = J[c, j]
        _cholesky_solve(L, n, column)
        for j in range(n):
            M_inv_Jt[j, c] = column[j]
    # Damped (Levenberg-Marquardt) inverse of the task-space mobility: finite torques near a singularity.
    mobility = np.empty((6, 6))
    for a in range(6):
        for b in range(6):
            s = 0.0
            for j in range(n):
                s += J[a, j] * M_inv_Jt[j, b]
            mobility[a, b] = s
        mobility[a, a] += params[_DAMP]
    task = np.empty(6)
    for a in range(6):
        s = target[a] - bias_rate[a]
        for j in range(n):
            s -= J[a, j] * posture[j]
        task[a] = s
    L6 = np.empty((6, 6))
    _cholesky(mobility, 6, L6)
    _cholesky_solve(L6, 6, task)
    qdd = np.empty(n)
    for j in range(n):
        s = posture[j]
        for c in range(6):
            s += M_inv_Jt[j, c] * task[c]
        qdd[j] = s
    for i in range(n):
        s = bias[i]
        for j in range(n):
            s += M_full[i, j] * qdd[j]
        tau[i] = s


@njit(cache=True)
def _cholesky(A, n, L):
    """The lower Cholesky factor of ``A[:n, :n]`` (symmetric positive definite) into ``L``."""
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = np.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
        for j in range(i + 1, n):
            L[i, j] = 0.0


@njit(cache=True)
def _cholesky_solve(L, n, b):
    """``b`` overwritten by the solution of ``L Lᵀ x = b``."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * b[k]
        b[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= L[k, i] * b[k]
        b[i] = s / L[i, i]
