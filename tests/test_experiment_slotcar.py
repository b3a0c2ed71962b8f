"""The slotcar experiment's own measures (experiments/slotcar.py): when an open-loop replay
loses phase, and the closed loop in which a de-slotted car is put back and drives on. The
whole experiment at its quick scale is checked against golden curves (test_golden.py)."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lab.domains.slotcar.constants import TRACK_LENGTH
from lab.domains.slotcar.experts import camera_driver, steady_command
from lab.harness import get_experiment

get_experiment("slotcar")
slotcar = importlib.import_module("lab_experiments.slotcar")


def test_drift_time_is_when_the_arc_positions_stop_correlating():
    dt = 0.1
    t = np.arange(3000) * dt
    expert = 2.3 * t  # unwrapped arc position (m): 2.3 m/s, a lap every 6.1 s
    assert slotcar.drift_time(expert, expert.copy(), dt)[0] == np.inf
    # A replay a little slower than the expert falls behind by a lap's fraction each lap: the
    # smaller the mismatch, the later it is out of phase (10 s windows: 0.1 s resolution is not
    # the point, the order is).
    drifts = [slotcar.drift_time(expert, slow * expert, dt)[0] for slow in (0.9, 0.97, 0.99, 0.995)]
    assert 0 < drifts[0] < drifts[1] < drifts[2] < drifts[3] < 300
    _, correlations = slotcar.drift_time(expert, 0.995 * expert, dt)
    assert correlations[0] > 0.9 and min(correlations) < slotcar.DRIFT_CORRELATION
    # A replay that de-slotted at 25 s, in phase until then, drifted when it came off.
    assert slotcar.drift_time(expert, expert[:250].copy(), dt)[0] == pytest.approx(25.0)


class _Constant(slotcar.Policy):
    """One command throughout; counts the steps it drives."""

    def __init__(self, command: float):
        self.command, self.steps = np.array([command]), 0

    def act(self, observation):
        self.steps += 1
        return self.command.copy()


@pytest.fixture(scope="module")
def race():
    env = slotcar.yaw_rate_env(max_episode_steps=1000)
    return env, camera_driver(env, seed=0)


def test_a_car_that_de_slots_is_put_back_and_drives_the_whole_run(race):
    env, expert = race
    full_supply = _Constant(255.0)  # too fast for the first curve, every time
    result = slotcar.closed_loop(full_supply, env, expert, steps=300, seed=1, start_state=env.unwrapped.task.state_on_slot(0.0),
                                 expert_lap_s=6.3)
    assert full_supply.steps == 300
    assert result["deslots"] >= 3 and result["laps"] > 0
    assert result["command_rmse"] > 50  # the expert brakes for the curves full supply takes


def test_a_gentle_steady_command_laps_without_de_slotting(race):
    env, expert = race
    speed = 1.3  # m/s: 000's car at a walking pace
    result = slotcar.closed_loop(_Constant(float(steady_command(speed))), env, expert, steps=300, seed=1,
                                 start_state=env.unwrapped.task.state_on_slot(0.0), expert_lap_s=6.3)
    assert result["deslots"] == 0
    assert result["laps"] == pytest.approx(speed * 30.0 / TRACK_LENGTH, rel=0.15)  # less the start from rest
    assert result["lap_time_ratio"] == pytest.approx((30.0 / result["laps"]) / 6.3)
