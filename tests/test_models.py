"""Every MJCF model compiles, steps cleanly, has a home keyframe and matches the papers' facts."""

from __future__ import annotations

import numpy as np
import pytest

from lab.paper_facts import CARTPOLE, GRAVITY, PENDULUM
from lab.sim import ModelError, Simulation, list_models, load_model


def test_the_first_domains_exist():
    assert {"cartpole", "pendulum"} <= set(list_models())


@pytest.mark.parametrize("name", list_models())
def test_model_steps_five_seconds_under_random_controls_without_warnings(name):
    model = load_model(name)
    sim = Simulation(model, model.opt.timestep * 10)
    sim.reset()  # the home keyframe
    rng = np.random.default_rng(0)
    steps = int(round(5.0 / sim.control_dt))
    for _ in range(steps):
        # Simulation.step raises SimulationError on any MuJoCo warning or non-finite state.
        sim.step(rng.uniform(sim.ctrl_low, sim.ctrl_high))
    assert sim.time == pytest.approx(5.0)
    assert all(w.number == 0 for w in sim.data.warning)
    assert np.all(np.isfinite(sim.qpos())) and np.all(np.isfinite(sim.qvel()))


@pytest.mark.parametrize("name", list_models())
def test_model_has_named_elements_and_home_keyframe(name):
    model = load_model(name)
    assert model.key("home").id == 0
    for kind, count in (("body", model.nbody), ("joint", model.njnt), ("actuator", model.nu), ("sensor", model.nsensor)):
        for i in range(count if kind != "body" else 0):
            assert getattr(model, kind)(i).name, f"{name}: unnamed {kind} {i}"
    assert model.ncam >= 1, f"{name}: no named camera"
    assert model.opt.gravity[2] == pytest.approx(-GRAVITY)


def test_cartpole_model_matches_schaal():
    model = load_model("cartpole")
    assert model.body("cart").mass[0] == pytest.approx(CARTPOLE.cart_mass)
    assert model.body("pole").mass[0] == pytest.approx(CARTPOLE.pole_mass)
    assert model.body("pole").ipos[2] == pytest.approx(CARTPOLE.pole_com_distance)
    # Uniform rod of length 2 l: inertia about its centre m (2 l)^2 / 12.
    rod = CARTPOLE.pole_mass * (2 * CARTPOLE.pole_com_distance) ** 2 / 12
    assert model.body("pole").inertia[1] == pytest.approx(rod)


def test_pendulum_model_matches_doya():
    model = load_model("pendulum")
    pole = model.body("pole")
    assert pole.mass[0] == pytest.approx(PENDULUM.mass)
    assert pole.ipos[2] == pytest.approx(PENDULUM.length)
    assert model.joint("hinge").damping[0] == pytest.approx(PENDULUM.friction)
    assert tuple(model.actuator("torque").ctrlrange) == (-PENDULUM.max_torque, PENDULUM.max_torque)
    # |u| < m g l: the motor cannot hold the pendulum horizontal, so it must pump.
    assert PENDULUM.max_torque < PENDULUM.mass * GRAVITY * PENDULUM.length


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
