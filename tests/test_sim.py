"""lab.sim: loading MJCF, control-rate stepping, noise wrappers, sensor delay, divergence checks, linearisation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import lab
from lab.sim import ActuatorNoise, ModelError, SensorNoise, Simulation, SimulationError, list_models, load_model


def test_control_rate_must_be_a_multiple_of_the_timestep():
    model = load_model("cartpole")  # 600 Hz physics
    assert Simulation(model, 1 / 60).n_substeps == 10
    assert Simulation(model, 1 / 600).n_substeps == 1
    with pytest.raises(ValueError, match=r"not an integer multiple of the physics timestep"):
        Simulation(model, 1 / 70)
    with pytest.raises(ValueError, match=r"70 Hz"):
        lab.make("cartpole", control_rate_hz=70.0)
    with pytest.raises(ValueError, match="positive"):
        Simulation(model, 0.0)


def test_sensor_readout_by_name():
    sim = Simulation.from_name("cartpole", control_rate_hz=60)
    sim.reset(qpos=[0.3, -0.2], qvel=[0.1, 0.5])
    assert sim.sensor("cart_position")[0] == pytest.approx(0.3)
    assert sim.sensor("pole_angle")[0] == pytest.approx(-0.2)
    assert sim.sensors(["cart_velocity", "pole_angular_velocity"]) == pytest.approx([0.1, 0.5])
    # The pole tip of a 1.5 m pole tilted by -0.2 rad.
    assert sim.sensor("pole_tip_position") == pytest.approx([0.3 + 1.5 * np.sin(-0.2), 0.0, 1.5 * np.cos(-0.2)])
    with pytest.raises(KeyError, match="pole_angle"):
        sim.sensor("pole_angel")


def test_non_finite_or_misshapen_action_is_refused_and_nothing_moves():
    sim = Simulation.from_name("cartpole", control_rate_hz=60)
    sim.reset()
    with pytest.raises(ValueError, match=r"action\[0\] is nan"):
        sim.step([np.nan])
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        sim.step([1.0, 2.0])
    assert sim.time == 0.0
    env = lab.make("cartpole")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action\[0\] is inf"):
        env.step(np.array([np.inf]))


def test_divergence_raises_simulation_error_with_time_and_quantity():
    sim = Simulation.from_name("pendulum", control_rate_hz=60)
    sim.reset(qvel=[1e12])  # MuJoCo flags the velocity as bad and would silently reset
    with pytest.raises(SimulationError) as err:
        sim.step([0.0])
    assert err.value.quantity.startswith("mjWARN_BAD")
    assert err.value.time >= 0 and "t = " in str(err.value)

    sim.reset()
    sim.data.qpos[0] = np.nan  # a state gone non-finite some other way
    with pytest.raises(SimulationError, match=r"qpos\[0\]|mjWARN_BADQPOS"):
        sim.step([0.0])


def _delay_run(control_rate_hz: float, delay: float, steps: int = 240):
    env = lab.make("pendulum", control_rate_hz=control_rate_hz, observation_delay=delay, initial_angle=0.3,
                   initial_angle_spread=0.0)
    obs, info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    observations, states = [obs], [info["state"]]
    for _ in range(steps):
        obs, _, _, _, info = env.step(rng.uniform(-5, 5, size=1))
        observations.append(obs)
        states.append(info["state"])
    return np.array(observations)[:, 0], np.array(states)[:, 0]


def _best_lag(observed: np.ndarray, true: np.ndarray, max_lag: int) -> int:
    errors = [np.mean((observed[max_lag:] - true[max_lag - k : len(true) - k]) ** 2) for k in range(max_lag + 1)]
    return int(np.argmin(errors))


@pytest.mark.parametrize("name", list_models())
@pytest.mark.parametrize("delay", [0.0, 0.05])
def test_split_control_steps_equal_mj_step_then_mj_forward_bit_for_bit(name, delay):
    """``Simulation.advance``'s split form (mj_step2, mj_step × (n − 1), mj_step1) against the
    plain one (mj_step × n, mj_forward) on a twin: positions, velocities, every sensor and the
    delayed sensors' histories, with pushes hard enough to reach the joint limits and random
    applied forces (the ForceDisturbance wrapper's way in)."""
    reference = load_model(name)
    delays = {reference.sensor(i).name: delay for i in range(reference.nsensor)} if delay else {}
    sim = Simulation(load_model(name, sensor_delays=delays), 10 * reference.opt.timestep)
    assert sim.split_steps == (name != "slotcar")  # its accelerometer needs the acceleration stage
    twin_model = load_model(name, sensor_delays=delays)
    twin = mujoco.MjData(twin_model)
    sim.reset()
    mujoco.mj_resetDataKeyframe(twin_model, twin, twin_model.key("home").id)
    mujoco.mj_forward(twin_model, twin)
    twin.history[:] = sim.data.history  # the filled delay lines of Simulation.reset
    rng = np.random.default_rng(0)
    reached = 0.0
    for k in range(900):
        command = np.full(sim.nu, 1.0 if (k // 150) % 2 else -1.0) * sim.ctrl_high * rng.uniform(0.5, 1.0)
        push = rng.standard_normal(sim.model.nv) * 2.0 * sim.model.dof_M0  # ~2 m/s^2 or rad/s^2 per dof
        sim.data.qfrc_applied[:] = twin.qfrc_applied[:] = push
        sim.advance(command)
        twin.ctrl[:] = command
        mujoco.mj_step(twin_model, twin, sim.n_substeps)
        mujoco.mj_forward(twin_model, twin)
        for field in ("time", "qpos", "qvel", "sensordata", "history", "qacc_warmstart"):
            assert np.array_equal(getattr(sim.data, field), getattr(twin, field)), (k, field)
        reached = max(reached, float(np.max(np.abs(sim.data.qpos))))
    if name == "cartpole":  # the cart ran into its end stops: the limit constraints were active
        assert reached >= sim.model.jnt_range[0, 1] - 0.05


@pytest.mark.parametrize("option, sensor", [('integrator="RK4"', '<jointpos joint="hinge"/>'),
                                            ("", '<accelerometer site="tip"/>')])
def test_control_steps_stay_whole_where_mj_step1_cannot_stand_in_for_mj_forward(option, sensor):
    """An RK4 model (mj_step2 would integrate it by Euler) or an acceleration-stage sensor (not
    evaluated by mj_step1) keeps mj_step + mj_forward, and the reading is the current one."""
    xml = f"""<mujoco><option timestep="0.01" {option}/><worldbody><body><joint name="hinge" axis="0 1 0"/>
      <geom size="0.05" fromto="0 0 0 0 0 -1" type="capsule"/><site name="tip" pos="0 0 -1"/></body></worldbody>
      <actuator><motor joint="hinge"/></actuator><sensor>{sensor}</sensor></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    sim = Simulation(model, 0.05)
    assert not sim.split_steps
    sim.reset(keyframe=None, qpos=[0.4])
    sim.advance(np.array([0.3]))
    reading = sim.data.sensordata.copy()
    mujoco.mj_forward(model, sim.data)
    assert np.array_equal(reading, sim.data.sensordata)


def test_configured_observation_delay_of_120_ms_is_observed():
    # At 600 Hz control, 120 ms is exactly 72 physics steps: readings equal the state 72 steps ago.
    observed, true = _delay_run(600.0, 0.12, steps=600)
    np.testing.assert_allclose(observed[72:], true[:-72], atol=1e-12)
    assert _best_lag(observed, true, 100) == 72
    # Until the delay has passed, the reading is the initial state (the world existed before t = 0).
    np.testing.assert_allclose(observed[:72], true[0], atol=1e-12)
    # At the paper's 60 Hz, 120 ms is 7.2 control steps: the observed lag is 7 (within one step).
    observed, true = _delay_run(60.0, 0.12)
    assert abs(_best_lag(observed, true, 20) * (1 / 60) - 0.12) <= 1 / 60
    # And with no delay configured the observation is the state itself.
    observed, true = _delay_run(60.0, 0.0)
    np.testing.assert_allclose(observed, true, atol=1e-12)


def test_sensor_noise_is_seeded_consistent_within_a_step_and_has_the_configured_size():
    sim = SensorNoise(Simulation.from_name("cartpole", control_rate_hz=60), {"pole_angle": 0.01})
    sim.reset(rng=np.random.default_rng(1))
    first = sim.sensor("pole_angle")
    assert sim.sensor("pole_angle") == first  # one draw per step, not per read
    assert sim.sensor("cart_position")[0] == 0.0  # unlisted sensors stay clean
    readings = []
    for _ in range(2000):
        sim.step([0.0])
        readings.append(sim.sensor("pole_angle")[0] - sim.unwrapped.sensor("pole_angle")[0])
    assert np.std(readings) == pytest.approx(0.01, rel=0.1)
    assert abs(np.mean(readings)) < 0.001
    again = SensorNoise(Simulation.from_name("cartpole", control_rate_hz=60), {"pole_angle": 0.01})
    again.reset(rng=np.random.default_rng(1))
    assert again.sensor("pole_angle") == first
    with pytest.raises(KeyError, match="pole_angel"):
        SensorNoise(Simulation.from_name("cartpole", control_rate_hz=60), {"pole_angel": 0.01})


def test_actuator_noise_composes_with_sensor_noise_and_perturbs_the_executed_command():
    base = Simulation.from_name("cartpole", control_rate_hz=60)
    sim = ActuatorNoise(SensorNoise(base, {"pole_angle": 0.01}), std=2.0)
    assert sim.unwrapped is base
    sim.reset(rng=np.random.default_rng(3))
    executed = []
    for _ in range(500):
        sim.step([1.0])
        executed.append(sim.executed_ctrl()[0])
    assert np.mean(executed) == pytest.approx(1.0, abs=0.3)
    assert np.std(executed) == pytest.approx(2.0, rel=0.15)
    with pytest.raises(ValueError, match="std"):
        ActuatorNoise(base, std=-1.0)


def test_linearize_leaves_the_state_untouched():
    sim = Simulation.from_name("cartpole", control_rate_hz=60)
    sim.reset(qpos=[0.1, 0.05], qvel=[0.2, -0.1])
    before = (sim.qpos(), sim.qvel(), sim.time, sim.sensors(sim.sensor_names))
    A, B = sim.linearize([0.0])
    assert A.shape == (4, 4) and B.shape == (4, 1)
    after = (sim.qpos(), sim.qvel(), sim.time, sim.sensors(sim.sensor_names))
    for x, y in zip(before, after):
        np.testing.assert_array_equal(x, y)


def test_linearization_predicts_a_small_perturbation():
    sim = Simulation.from_name("cartpole", control_rate_hz=60)
    sim.reset(qpos=[0.0, 0.1], qvel=[0.0, 0.0])
    A, B = sim.linearize([0.5])
    x0 = np.concatenate([sim.qpos(), sim.qvel()])
    delta = np.array([0.0, 1e-4, 0.0, 1e-4])
    sim.step([0.5])
    nominal = np.concatenate([sim.qpos(), sim.qvel()])
    sim.reset(qpos=x0[:2] + delta[:2], qvel=x0[2:] + delta[2:])
    sim.step([0.5 + 1e-4])
    perturbed = np.concatenate([sim.qpos(), sim.qvel()])
    np.testing.assert_allclose(perturbed - nominal, A @ delta + B[:, 0] * 1e-4, rtol=1e-3, atol=1e-9)


def test_an_env_with_an_observation_delay_still_linearises():
    delayed = lab.make("cartpole", observation_delay=0.12).unwrapped
    plain = lab.make("cartpole").unwrapped
    for a, b in zip(delayed.linearize(np.zeros(4), np.zeros(1)), plain.linearize(np.zeros(4), np.zeros(1))):
        np.testing.assert_array_equal(a, b)


def test_force_disturbance_moves_the_system_but_is_not_measured_as_an_action():
    quiet = lab.make("cartpole", initial_angle_spread=0.0).unwrapped
    windy = lab.make("cartpole", initial_angle_spread=0.0, disturbance_std={"slider": 2.0}).unwrapped
    quiet.reset(seed=0)
    windy.reset(seed=0)
    for _ in range(60):
        _, _, _, _, info_q = quiet.step(np.zeros(1))
        _, _, _, _, info_w = windy.step(np.zeros(1))
    assert info_w["executed_action"] == pytest.approx([0.0])  # not in the recorded action
    assert abs(info_w["state"][0] - info_q["state"][0]) > 1e-3  # but the cart moved
    again = lab.make("cartpole", initial_angle_spread=0.0, disturbance_std={"slider": 2.0}).unwrapped
    again.reset(seed=0)
    for _ in range(60):
        _, _, _, _, info_a = again.step(np.zeros(1))
    np.testing.assert_array_equal(info_a["state"], info_w["state"])  # seeded
    with pytest.raises(KeyError, match="slidr"):
        lab.make("cartpole", disturbance_std={"slidr": 1.0})


def test_mjcf_typo_gives_error_with_line_number(tmp_path):
    bad = tmp_path / "typo.xml"
    bad.write_text(
        "<mujoco>\n  <worldbody>\n    <body>\n      <joint type='hinj'/>\n"
        "      <geom size='0.1'/>\n    </body>\n  </worldbody>\n</mujoco>\n"
    )
    with pytest.raises(ModelError) as err:
        load_model(bad)
    message = str(err.value)
    assert str(bad) in message and "line 4" in message and "hinj" in message


def test_unknown_model_name_lists_the_known_ones():
    with pytest.raises(ModelError, match="cartpole"):
        load_model("cartpol")


@pytest.mark.parametrize("name", list_models())
def test_collision_detection_is_off_only_where_no_geom_can_collide(name):
    # A model with nothing to collide disables contact (<flag contact="disable"/>) for speed; the
    # flag hides nothing only while every geom is visual, so a model whose geoms can collide (or
    # that has explicit <contact><pair> elements, which collide regardless of contype) must not
    # set it: the flag is on exactly where no geom can collide.
    model = load_model(name)
    can_collide = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    flag_on = bool(model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT)
    nothing_collides = not can_collide.any() and model.npair == 0
    assert flag_on == nothing_collides, ("flag on" if flag_on else "flag off",
                                         [model.geom(i).name for i in np.flatnonzero(can_collide)], model.npair)


def test_rendering_works_when_mujoco_is_imported_before_lab():
    """Was: ``import mujoco`` first (no MUJOCO_GL) left mujoco on GLFW, and rendering failed on
    a server; lab.sim now points mujoco's renderer at the backend it chooses."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY",
                                                            "WAYLAND_DISPLAY")}
    script = ("import mujoco, lab\n"
              "env = lab.make('lab/CartPole-v0', render_mode='rgb_array', render_width=64, render_height=48)\n"
              "env.reset(seed=0); frame = env.render()\n"
              "print(frame.shape, int(frame.std() > 1))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[-2] == "(48, 64, 3) 1"
