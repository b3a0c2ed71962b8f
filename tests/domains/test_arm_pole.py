"""The arm-held pole (001 §2.3): the model carries the constants, the servo executes commanded
fingertip accelerations inexactly but within its documented error, vision sees the blobs 7
frames late, the rendered and fast vision paths agree, and an LQR on the true state balances."""

from __future__ import annotations

import numpy as np
import pytest

import lab
from lab.domains.arm_pole import constants as c
from lab.domains.arm_pole.dynamics import discrete_upright_model, effective_length
from lab.domains.arm_pole.vision import pole_coordinates
from lab.experts.lqr import lqr
from lab.rollout import rollout
from lab.sim import load_model


def test_arm_pole_model_matches_constants():
    model = load_model("arm_pole")
    assert [model.joint(i).name for i in range(7)] == list(c.ARM_JOINTS)
    for body, link in (("shoulder", "upper_arm"), ("forearm", "forearm"), ("hand", "hand")):
        assert model.body(body).mass[0] == pytest.approx(c.LINK_MASSES[link])
    assert tuple(model.actuator_ctrlrange[:, 1]) == pytest.approx(c.TORQUE_LIMITS)
    assert model.actuator_dynprm[:, 0] == pytest.approx([c.ACTUATOR_TIME_CONSTANT] * 7)
    assert model.dof_damping[:7] == pytest.approx([c.JOINT_DAMPING] * 7)
    assert tuple(model.key("home").qpos[:7]) == pytest.approx(c.HOME_POSTURE)
    assert 1.0 / model.opt.timestep == pytest.approx(10 * c.CONTROL_RATE_HZ)
    assert model.body("pole").mass[0] == pytest.approx(c.POLE_MASS)
    assert model.body("shoulder").pos == pytest.approx(c.SHOULDER_POSITION)


def test_home_posture_puts_the_finger_up_at_home():
    env = lab.make("lab/ArmPole-v0").unwrapped
    env.reset(seed=0, options={"state": np.zeros(8)})
    assert env.physics.fingertip_position() == pytest.approx(np.zeros(3), abs=1e-5)
    assert env.physics.pole_axis() == pytest.approx([0, 0, 1], abs=1e-6)


def test_the_pole_is_resized_to_the_config():
    env = lab.make("lab/ArmPole-v0", pole_length=1.25, pole_mass=0.25).unwrapped
    model = env.physics.model
    assert model.body("pole").mass[0] == pytest.approx(0.25)
    assert model.body("pole").ipos[2] == pytest.approx(0.625)
    assert model.body("pole").inertia[0] == pytest.approx(0.25 * 1.25**2 / 12, rel=1e-3)
    env.reset(seed=0, options={"state": np.zeros(8)})
    low, high = env.physics.data.site_xpos[[model.site("blob_low").id, model.site("blob_high").id]]
    assert high[2] - low[2] == pytest.approx((c.BLOB_FRACTIONS[1] - c.BLOB_FRACTIONS[0]) * 1.25)


def test_reset_from_a_state_places_the_fingertip_and_the_pole():
    env = lab.make("lab/ArmPole-v0").unwrapped
    state = np.array([0.1, -0.2, 0.05, 0.3, -0.08, 0.1, -0.04, -0.2])
    _, info = env.reset(seed=0, options={"state": state})
    np.testing.assert_allclose(info["state"], state, atol=1e-8)
    with pytest.raises(ValueError, match="outside the workspace"):
        env.reset(options={"state": [0.3, 0, 0, 0, 0.3, 0, 0, 0]})
    # A start past the fail angle has dropped already (at a tilt of pi/2 its joint rates were ~1e10 rad/s).
    with pytest.raises(ValueError, match="past the fail angle"):
        env.reset(options={"state": [0, 0, np.pi / 2, 0.1, 0, 0, 0, 0]})


@pytest.mark.parametrize("overrides, message", [
    ({"vision": "x-ray"}, "vision must be one of"),
    ({"mass_error": 1.0}, "mass_error must be below 1"),
    ({"observation_delay": 0.1}, "vision_delay"),
    ({"disturbance_std": {"elbow": 0.1}}, "do not apply"),
    ({"pole_length": -1.0}, "pole_length must be a finite number > 0, got -1.0"),
    ({"pole_length": 1e-9}, "pole_length must be from 0.2 to 1.25 m"),  # NaN tilts before the bound
    ({"pole_length": 2.0}, "pole_length must be from 0.2 to 1.25 m"),
    ({"pole_mass": 5.0}, "pole_mass must be from 0.01 to 1.0 kg"),
    ({"fail_angle": 1.5}, "fail_angle must be at most"),
    ({"initial_angle_spread": 1.5}, "initial_angle_spread must be at most fail_angle"),  # all-NaN resets before
    ({"vision_delay": 1e6}, "vision_delay must be a whole number of frames"),  # a MemoryError at reset before
    ({"vision_delay": 0.001}, r"0.06 frames; e.g. 0.0 s is 0"),  # silently 0 frames before
])
def test_bad_config_is_refused_by_name(overrides, message):
    with pytest.raises(ValueError, match=message):
        lab.make("lab/ArmPole-v0", **overrides)


@pytest.mark.parametrize("length, mass", [(0.2, 0.01), (0.2, 1.0), (1.25, 0.01), (1.25, 1.0)])
def test_every_pole_the_config_accepts_gives_finite_observations(length, mass):
    """At the corners of the accepted poles, with the widest accepted start spread, resets and
    noisy steps give finite observations inside the observation space, or a failed trial."""
    env = lab.make("lab/ArmPole-v0", pole_length=length, pole_mass=mass, initial_angle_spread=c.FAIL_ANGLE)
    rng = np.random.default_rng(0)
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for _ in range(60):
            assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
            obs, _, terminated, _, info = env.step(rng.uniform(-c.MAX_ACCELERATION, c.MAX_ACCELERATION, 2))
            assert np.all(np.isfinite(info["state"]))
            if terminated:
                break


def test_the_longest_pole_is_in_view_at_every_reachable_start_tilted_in_one_axis():
    """``POLE_LENGTH_RANGE``'s upper end: at 1.25 m both eyes see both blobs from every start the
    arm reaches (fingertip up to 0.12 m forward, 0.2 m back, 0.25 m aside, and between) with the
    pole tilted up to ``FAIL_ANGLE`` toward x or y. The bound is near the edge: tilted to the
    fail angle in both axes at once at the edge of the reach, a blob leaves a frame, and reset
    refuses that start, naming it."""
    reach = ((-0.2, 0.0), (0.0, 0.0), (0.12, 0.0), (0.0, -0.25), (0.0, 0.25), (-0.15, 0.15), (-0.15, -0.15),
             (0.1, 0.15), (0.1, -0.15))
    one_axis = [(t, 0.0) for t in (-c.FAIL_ANGLE, c.FAIL_ANGLE)] + [(0.0, t) for t in (-c.FAIL_ANGLE, c.FAIL_ANGLE)]
    both_axes = [(a, b) for a in (-c.FAIL_ANGLE, c.FAIL_ANGLE) for b in (-c.FAIL_ANGLE, c.FAIL_ANGLE)]

    def in_view(length, tilts):
        env = lab.make("lab/ArmPole-v0", pole_length=length, pixel_noise=0.0).unwrapped
        for x, y in reach:
            for tx, ty in [(0.0, 0.0), *tilts]:
                try:
                    env.reset(options={"state": [x, 0, tx, 0, y, 0, ty, 0]})
                except ValueError as error:
                    assert "out of an eye's frame" in str(error)
                    return False
        return True

    assert in_view(c.POLE_LENGTH_RANGE[1], one_axis)
    assert not in_view(c.POLE_LENGTH_RANGE[1], both_axes)


def test_commanded_noise_is_clipped_into_the_action_space():
    """The command noise is added (a zero command executes as N(0, std) per axis) and comes
    before the clip: the executed command never leaves the space."""
    env = lab.make("lab/ArmPole-v0", actuator_noise_std=5.0)
    env.reset(seed=0)
    noise = []
    for _ in range(400):
        _, _, terminated, _, info = env.step(np.zeros(2))
        noise.append(info["executed_action"])
        if terminated:
            env.reset()
    noise = np.array(noise)
    assert np.abs(noise.mean(axis=0)).max() < 0.6 and np.all(np.abs(noise.std(axis=0) - 5.0) < 0.5), noise.std(axis=0)
    env.reset(seed=0)
    executed = []
    for k in range(30):
        _, _, terminated, _, info = env.step(np.full(2, c.MAX_ACCELERATION * (-1) ** k))
        executed.append(info["executed_action"])
        if terminated:
            env.reset()
    executed = np.array(executed)
    assert np.all(np.abs(executed) <= c.MAX_ACCELERATION) and np.isin(np.abs(executed), c.MAX_ACCELERATION).any()
    assert all(env.action_space.contains(a) for a in executed)


def test_a_non_finite_task_state_ends_the_step_with_an_error_naming_it():
    from lab.sim.errors import SimulationError

    env = lab.make("lab/ArmPole-v0").unwrapped
    env.reset(seed=0)
    values = env.task.state(env.physics)
    env.task.state = lambda physics: values[:2] + [float("nan")] + values[3:]  # a state map that fails
    with pytest.raises(SimulationError, match="task state became non-finite.*theta_x"):
        env.step(np.zeros(2))


def _balance(env, seconds: float, *, excitation: float = 0.0, seed: int = 0):
    """Balance on the true state with the analytic LQR (an oracle: no delay, no vision); the
    rows (commanded, realised acceleration, true state) of each step and whether it dropped."""
    length = env.unwrapped.config.pole_length
    A, B = discrete_upright_model(length, env.unwrapped.dt)
    K = lqr(A, B, np.diag([10.0, 1.0, 10.0, 1.0]), 0.01, discrete=True).K
    _, info = env.reset(seed=seed)
    rng, rows = np.random.default_rng(seed), []
    for _ in range(int(seconds * 60)):
        s = info["state"]
        u = -np.array([K @ s[:4], K @ s[4:]]).ravel() + excitation * rng.standard_normal(2)
        _, _, terminated, _, info = env.step(u)
        rows.append(np.concatenate([info["executed_action"], info["fingertip_acceleration"], info["state"]]))
        if terminated:
            return np.array(rows), True
    return np.array(rows), False


def test_an_lqr_on_the_true_state_balances_every_pole():
    for name, (length, mass) in c.POLES.items():
        _, dropped = _balance(lab.make("lab/ArmPole-v0", pole_length=length, pole_mass=mass), 10.0)
        assert not dropped, name


def test_servo_executes_commands_within_its_documented_error():
    """The servo's documented error (``servo`` docstring): per axis, the realised acceleration
    over a step is the command scaled by 0.4-1.1 (the actuators' lag), offset by under 1.5
    m/s² (unmodelled pole and link masses), and scattered by under 1 m/s² rms."""
    env = lab.make("lab/ArmPole-v0")
    rows, dropped = _balance(env, 10.0, excitation=1.5)
    assert not dropped
    commanded, realised = rows[:, :2], rows[:, 2:4]
    for axis in range(2):
        slope, offset = np.polyfit(commanded[:, axis], realised[:, axis], 1)
        scatter = realised[:, axis] - (slope * commanded[:, axis] + offset)
        assert 0.4 < slope < 1.1 and abs(offset) < 1.5 and scatter.std() < 1.0, (axis, slope, offset, scatter.std())
    # Inexact, as 001's robot: the command is not what happens.
    assert np.abs(realised - commanded).mean() > 0.1
    # The height is held.
    assert abs(env.unwrapped.physics.fingertip_position()[2]) < 0.01


def _numpy_servo_law(servo, qpos, qvel, acceleration):
    """The servo's law (``servo`` docstring) stated in NumPy on MuJoCo's Python bindings: the
    reference its compiled form is checked against."""
    from lab.sim import mechanics

    model, data, n = servo.model, servo.data, len(c.ARM_JOINTS)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mechanics.forward_dynamics_terms(model, data)
    M_full, jacp, jacr, jdp, jdr = np.zeros((model.nv, model.nv)), *(np.zeros((3, model.nv)) for _ in range(4))
    site = model.site("fingertip").id
    mechanics.dense_mass_matrix(model, data, M_full)
    mechanics.site_jacobian(model, data, site, jacp, jacr)
    mechanics.site_jacobian_dot(model, data, site, jdp, jdr)
    M, q, qd = M_full[:n, :n], qpos[:n], qvel[:n]
    J, Jdot = np.vstack([jacp[:, :n], jacr[:, :n]]), np.vstack([jdp[:, :n], jdr[:, :n]])
    velocity, R, H = J @ qd, data.site_xmat[site].reshape(3, 3), servo.home_orientation
    error = 0.5 * np.array([R[1] @ H[2] - R[2] @ H[1], R[2] @ H[0] - R[0] @ H[2], R[0] @ H[1] - R[1] @ H[0]])
    (kp_z, kd_z), (kp_r, kd_r), (kp_n, kd_n) = c.HEIGHT_GAINS, c.ORIENTATION_GAINS, c.POSTURE_GAINS
    position = data.site_xpos[site]
    ax, ay = acceleration
    dx, dy = position[0] - c.FINGERTIP_HOME[0], position[1] - c.FINGERTIP_HOME[1]
    if np.hypot(dx, dy) > servo.safety_radius:
        ax, ay = -kp_z * dx - kd_z * velocity[0], -kp_z * dy - kd_z * velocity[1]
    target = np.concatenate([(ax, ay, kp_z * (servo.home_height - position[2]) - kd_z * velocity[2]),
                             kp_r * error - kd_r * velocity[3:]])
    M_inv_Jt = np.linalg.solve(M, J.T)
    mobility = J @ M_inv_Jt + 1e-4 * np.eye(6)
    posture = kp_n * (servo.home_posture - q) - kd_n * qd
    task = np.linalg.solve(mobility, target - Jdot @ qd - J @ posture)
    return M @ (M_inv_Jt @ task + posture) + data.qfrc_bias[:n]


def test_compiled_servo_agrees_with_its_numpy_statement():
    """The compiled law (Cholesky solves, written-out products) gives the NumPy statement's
    torques to rounding: within 1e-9 of each joint's torque limit, over states around home,
    commands across the action space and states past the safety radius (the safety stop).
    Rounding, not bit for bit: LU with pivoting and BLAS products order their sums otherwise;
    the mass matrix and the damped mobility are well conditioned, so the two differ by ~1e-12."""
    env = lab.make("lab/ArmPole-v0").unwrapped
    env.reset(seed=0)
    servo, rng = env.task.servo, np.random.default_rng(0)
    home_q = env.physics.data.qpos.copy()
    stopped = 0
    for k in range(200):
        qpos = home_q + rng.normal(0.0, 0.05 if k % 2 else 0.5, home_q.shape)
        qvel = rng.normal(0.0, 1.0, home_q.shape)
        command = rng.uniform(-c.MAX_ACCELERATION, c.MAX_ACCELERATION, 2)
        reference = _numpy_servo_law(servo, qpos, qvel, command)
        stopped += np.hypot(*(servo.data.site_xpos[servo.model.site("fingertip").id][:2] - c.FINGERTIP_HOME[:2])) > \
            servo.safety_radius
        np.testing.assert_allclose(servo.torques(qpos, qvel, command), reference, rtol=0, atol=1e-9 * servo.limits.max())
    assert 10 < stopped < 150  # both branches of the law were checked


def test_servo_drive_is_its_torques_then_mujoco_steps():
    """``drive`` (one compiled call per control step) writes the same controls and reaches the
    same state, bit for bit, as the servo's torques plus each noise row, stepped from Python."""
    import mujoco

    env = lab.make("lab/ArmPole-v0").unwrapped
    env.reset(seed=1)
    physics, servo, rng = env.physics.simulation, env.task.servo, np.random.default_rng(1)
    model, data = physics.model, physics.data
    twin = mujoco.MjData(model)
    twin.qpos[:], twin.qvel[:], twin.act[:] = data.qpos, data.qvel, data.act
    mujoco.mj_forward(model, twin)
    for _ in range(5):
        command = rng.uniform(-3.0, 3.0, 2)
        noise = rng.normal(0.0, 1.0, (physics.n_substeps, model.nu))
        servo.drive(model, data, command, noise)
        for row in noise:
            twin.ctrl[:] = servo.torques(twin.qpos, twin.qvel, command) + row
            mujoco.mj_step(model, twin)
        mujoco.mj_forward(model, twin)
        assert data.qpos.tobytes() == twin.qpos.tobytes() and data.qvel.tobytes() == twin.qvel.tobytes()
        assert data.ctrl.tobytes() == twin.ctrl.tobytes() and data.act.tobytes() == twin.act.tobytes()


def test_vision_sees_the_blobs_seven_frames_late():
    env = lab.make("lab/ArmPole-v0", pixel_noise=0.0)
    assert env.unwrapped.task.delay_frames == 7
    obs, info = env.reset(seed=0)
    truths, seen = [], []
    rng = np.random.default_rng(0)
    for _ in range(40):
        truths.append(info["state"][[0, 4, 2, 6]])
        obs, _, _, _, info = env.step(rng.normal(0, 3, 2))
        seen.append(pole_coordinates(obs, env.unwrapped.config.pole_length))
    truths, seen = np.array(truths), np.array(seen)
    # The measurement at step k matches the truth of the step 7 frames earlier, best of all lags.
    errors = {lag: np.abs(seen[lag:] - truths[1 : len(truths) - lag + 1]).mean() for lag in range(3, 12)}
    assert min(errors, key=errors.get) == 7
    assert errors[7] < 0.2 * errors[3]


def test_rendered_and_fast_vision_agree():
    """While balancing, both paths measure the fingertip within 3 mm and the tilts within
    0.005 rad rms of the truth (rendered: the blobs' image moments; fast: projected centres
    with 0.15 px noise, quantised to 0.1 px)."""
    for path in ("fast", "rendered"):
        env = lab.make("lab/ArmPole-v0", vision=path, vision_delay=0.0, initial_angle_spread=0.1)
        length = env.unwrapped.config.pole_length
        A, B = discrete_upright_model(length, env.unwrapped.dt)
        K = lqr(A, B, np.diag([10.0, 1.0, 10.0, 1.0]), 0.01, discrete=True).K
        obs, info = env.reset(seed=3)
        errors = []
        for k in range(60):
            s = info["state"]
            obs, _, _, _, info = env.step(-np.array([K @ s[:4], K @ s[4:]]).ravel())
            errors.append(pole_coordinates(obs, length) - info["state"][[0, 4, 2, 6]])
        rms = np.sqrt(np.mean(np.square(errors), axis=0))
        assert rms[:2].max() < 0.003 and rms[2:].max() < 0.005, (path, rms)
        assert info["vision_lost"] == 0


def test_same_seed_same_trial_different_robot_different_servo():
    a, _ = _balance(lab.make("lab/ArmPole-v0"), 1.0, excitation=1.0)
    b, _ = _balance(lab.make("lab/ArmPole-v0"), 1.0, excitation=1.0)
    other, _ = _balance(lab.make("lab/ArmPole-v0", robot_seed=1), 1.0, excitation=1.0)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, other)


def test_effective_length_of_a_uniform_rod():
    # A rod pivoted at its end: I = m L^2 / 3 about the pivot, COM at L / 2: l = I / (m L / 2).
    assert effective_length(1.5) == pytest.approx(1.0)


def test_modelled_people_balance_sixty_seconds_in_most_trials():
    """Three people on three poles each balance 60 s (10 of 10 did when the parameters were set,
    and every one of arm-pole's 10 full-scale demonstrations succeeded at its first attempt)."""
    from lab.domains.arm_pole import person

    balanced = 0
    for seed, pole in zip(range(3), ("short", "heavy", "light")):
        length, mass = c.POLES[pole]
        env = lab.make("lab/ArmPole-v0", pole_length=length, pole_mass=mass, robot_seed=seed)
        demonstrator = person(env, seed=seed)
        trajectory = rollout(env, demonstrator, steps=3600, seed=seed)
        balanced += len(trajectory.t) == 3600 and not trajectory.info["terminated"]
    assert balanced == 3


def test_a_person_has_internal_state():
    """The same measurement after different pasts gives different commands (the filter, the
    remembered commands, the integral), and the same past the same command."""
    from lab.domains.arm_pole import person

    env = lab.make("lab/ArmPole-v0")
    obs, _ = env.reset(seed=0)
    a, b = person(env, seed=0), person(env, seed=0)
    for p in (a, b):
        p.reset()
    a.act(obs); a.observe(np.array([2.0, 0.0]))
    b.act(obs); b.observe(np.array([-2.0, 0.0]))
    assert not np.allclose(a.act(obs), b.act(obs))
    assert np.array_equal(person(env, seed=0).act(obs), person(env, seed=0).act(obs))
