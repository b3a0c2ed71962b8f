"""lab.envs.selection: an env observing only some of its labelled entries."""

from __future__ import annotations

import numpy as np
import pytest

import lab
from lab.envs.selection import select_observations


def test_the_named_entries_in_the_order_asked_for():
    full, part = lab.make("cartpole"), select_observations(lab.make("cartpole"), ["theta", "x"])
    assert part.observation_space.shape == (2,) and part.observation_names == ("theta", "x")
    a, _ = full.reset(seed=3)
    b, _ = part.reset(seed=3)
    for k in range(50):
        np.testing.assert_array_equal(b, a[[2, 0]])
        assert part.observation_space.contains(b)
        action = np.array([np.sin(k / 5.0)])
        a, *_ = full.step(action)
        b, *_ = part.step(action)


def test_unknown_labels_and_image_observations_are_refused_by_name():
    with pytest.raises(ValueError, match=r"unknown or no labels \['tilt'\].*'theta_dot'"):
        select_observations(lab.make("cartpole"), ["theta", "tilt"])
    with pytest.raises(ValueError, match="unknown or no labels"):
        select_observations(lab.make("cartpole"), [])
    with pytest.raises(ValueError, match="needs a vector .*observation; lab/SlotcarSeen-v0"):
        select_observations(lab.make("slotcar/race-seen"), ["gyro_z"])
