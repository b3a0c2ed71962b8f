"""The cart-pole domain: its MJCF model carries 001's numbers (the constants module), its
accessors read the true state, and the balance task fails past 12 degrees."""

from __future__ import annotations

import numpy as np
import pytest

import lab
from lab.domains.cartpole import constants as c
from lab.sim import load_model


def test_cartpole_model_matches_schaal():
    model = load_model("cartpole")
    assert model.opt.gravity[2] == pytest.approx(-c.GRAVITY)
    assert model.body("cart").mass[0] == pytest.approx(c.CART_MASS)
    assert model.body("pole").mass[0] == pytest.approx(c.POLE_MASS)
    assert model.body("pole").ipos[2] == pytest.approx(c.POLE_COM_DISTANCE)
    # Uniform rod of length 2 l: inertia about its centre m (2 l)^2 / 12.
    rod = c.POLE_MASS * (2 * c.POLE_COM_DISTANCE) ** 2 / 12
    assert model.body("pole").inertia[1] == pytest.approx(rod)
    assert tuple(model.actuator("force").ctrlrange) == (-c.MAX_FORCE, c.MAX_FORCE)
    assert 1.0 / model.opt.timestep == pytest.approx(10 * c.CONTROL_RATE_HZ)


def test_cartpole_named_accessors_and_failure():
    env = lab.make("cartpole").unwrapped
    env.reset(options={"state": [0.5, -0.1, 0.05, 0.2]})
    physics = env.physics
    assert (physics.cart_position(), physics.cart_velocity(), physics.pole_angle(), physics.pole_angular_velocity()) == pytest.approx(
        (0.5, -0.1, 0.05, 0.2)
    )
    _, reward, terminated, _, _ = env.step(np.zeros(1))
    assert reward < 0 and not terminated
    env.reset(options={"state": [0.0, 0.0, 0.3, 0.0]})  # beyond 12 degrees
    assert env.step(np.zeros(1))[2]
