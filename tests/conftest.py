"""Shared fixtures. Rendering is off-screen (lab.sim picks EGL when there is no display)."""

from __future__ import annotations

import lab  # first: it pins NumPy's and OpenBLAS's CPU kernels before NumPy loads

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

# Property-based fuzzing: a small run in `make test` and CI; HYPOTHESIS_PROFILE=thorough for more.
settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True)
settings.register_profile("thorough", max_examples=2000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# Sensor noise of a plausible order for encoders, by the reading's unit (our choice, for tests
# only); other units get 1 % of a unit. Actuator noise: 1 % of the command's half range.
ENCODER_NOISE = {"m": 0.005, "m/s": 0.02, "rad": 0.005, "rad/s": 0.02}


def noisy_config(env_id: str) -> dict:
    """Sensor and actuator noise for any registered task, from its declared channels."""
    base = lab.make(env_id).unwrapped
    units, first = [], 0  # each sensor's unit: that of its first reading's label
    for sensor in base.observation_sensors:
        units.append(base.units[base.observation_names[first]])
        first += int(base.physics.model.sensor(sensor).dim[0])
    half_range = float(np.max(base.action_space.high - base.action_space.low)) / 2
    return {
        "sensor_noise_std": {s: ENCODER_NOISE.get(u, 0.01) for s, u in zip(base.observation_sensors, units)},
        "actuator_noise_std": 0.01 * half_range,
    }


TOY_EXPERIMENTS = Path(__file__).parent / "fixtures" / "experiments"  # toy-sweep and friends, for harness tests


@pytest.fixture
def toy_experiments(monkeypatch):
    """The registry finds the toy experiments of tests/fixtures/experiments (and only those)."""
    monkeypatch.setenv("LAB_EXPERIMENTS_PATH", str(TOY_EXPERIMENTS))


@pytest.fixture(params=lab.list_envs())
def env_id(request) -> str:
    return request.param


def random_actions(env, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(env.action_space.low, env.action_space.high, size=(n, *env.action_space.shape))
