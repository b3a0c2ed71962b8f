"""The arm-pole-dual experiment's pieces (experiments/arm_pole_dual.py and the demonstrations it
records, experiments/_arm_pole_demonstrations.py): the learners' data are
the vision pipeline's channels only (the delayed blob measurements and the fingertip acceleration
observed from them), never the simulator's state or the commands; and the claims are computed
from records. The whole experiment at its quick scale is checked against golden curves
(test_golden.py)."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from lab.data import Trajectory
from lab.domains.arm_pole import constants
from lab.domains.arm_pole.tasks import ArmPoleBalance
from lab.harness import Records, get_experiment

EXPERIMENT = get_experiment("arm-pole-dual")
dual = importlib.import_module("lab_experiments.arm_pole_dual")
demonstrations = importlib.import_module("lab_experiments._arm_pole_demonstrations")
shared = importlib.import_module("lab_experiments._arm_pole")
DT = 1.0 / constants.CONTROL_RATE_HZ
DELAY = 7
LENGTH = 1.0


def _blobs(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Blob measurements of an upright pole whose fingertip is at (x, y) from home."""
    tip = np.asarray(constants.FINGERTIP_HOME) + np.stack([x, y, np.zeros_like(x)], axis=1)
    up = np.array([0.0, 0.0, 1.0])
    low, high = (tip + f * LENGTH * up for f in constants.BLOB_FRACTIONS)
    return np.concatenate([low, high], axis=1)


def _recording(observations: np.ndarray, actions: np.ndarray, states=None) -> Trajectory:
    return Trajectory(t=np.arange(len(observations)) * DT, observations=observations, actions=actions, states=states)


def test_the_observed_action_is_the_fingertip_acceleration_seen_through_the_delay():
    # The fingertip moves as x(t) = A sin(w t); the measurement of frame k shows time k - DELAY.
    T, A, w = 600, 0.05, 2 * np.pi * 0.7
    t = np.arange(T) * DT
    seen = t - DELAY * DT
    recording = _recording(_blobs(A * np.sin(w * seen), -A * np.cos(w * seen)), np.zeros((T, 2)))
    view = demonstrations.vision_view(recording, LENGTH, DT, DELAY)
    # Command k is held over [t_k, t_k+1): the acceleration there, at its midpoint.
    mid = view.t + 0.5 * DT
    expected = np.stack([-A * w**2 * np.sin(w * mid), A * w**2 * np.cos(w * mid)], axis=1)
    assert np.max(np.abs(view.actions - expected)) < 0.03 * A * w**2  # the smoothing attenuates 0.7 Hz by ~2 %
    # A wrong alignment (one frame late) is visibly worse: the test can tell.
    late = np.stack([-A * w**2 * np.sin(w * (mid - DT)), A * w**2 * np.cos(w * (mid - DT))], axis=1)
    assert np.max(np.abs(view.actions - late)) > 3 * np.max(np.abs(view.actions - expected))
    # Rows are the recording's own observations: the vision pipeline's channel, unchanged.
    rows = np.round(view.t / DT).astype(int)
    np.testing.assert_array_equal(view.observations, recording.observations[rows])


def test_the_learners_see_neither_the_commands_nor_the_state():
    rng = np.random.default_rng(0)
    T = 300
    observations = _blobs(0.02 * np.cumsum(rng.standard_normal(T)) * DT, np.zeros(T))
    honest = _recording(observations, rng.standard_normal((T, 2)), states=rng.standard_normal((T, 4)))
    poisoned = _recording(observations, 1e6 * rng.standard_normal((T, 2)), states=np.full((T, 4), 1e9))
    a, b = (demonstrations.vision_view(r, LENGTH, DT, DELAY) for r in (honest, poisoned))
    np.testing.assert_array_equal(a.observations, b.observations)
    np.testing.assert_array_equal(a.actions, b.actions)
    assert a.states is None  # nothing of the simulator's state is passed on
    # The investigation's channel does carry the commands, row for row.
    commanded = demonstrations.vision_view(honest, LENGTH, DT, DELAY, channel="commanded")
    np.testing.assert_array_equal(commanded.actions, honest.actions[np.round(commanded.t / DT).astype(int)])


def test_poisoning_the_true_state_during_a_demonstration_changes_nothing_the_learner_sees(monkeypatch):
    setup = shared.run_setup(2)
    honest, _ = demonstrations.record_demonstration(setup, 2.0, 5)
    true_info = ArmPoleBalance._info

    def poisoned_info(self, *args, **kwargs):  # every state the env reports (reset and steps) is garbage
        info = true_info(self, *args, **kwargs)
        return {**info, "state": np.full_like(info["state"], 1e9)}

    monkeypatch.setattr(ArmPoleBalance, "_info", poisoned_info)
    poisoned, _ = demonstrations.record_demonstration(setup, 2.0, 5)
    assert np.all(poisoned.states == 1e9) and not np.any(honest.states == 1e9)  # the poison did reach the recording
    a, b = (demonstrations.vision_view(r, setup["pole_length"], DT, DELAY) for r in (honest, poisoned))
    np.testing.assert_array_equal(a.observations, b.observations)
    np.testing.assert_array_equal(a.actions, b.actions)


def test_bad_input_is_refused_with_its_reason():
    short = _recording(_blobs(np.zeros(10), np.zeros(10)), np.zeros((10, 2)))
    with pytest.raises(ValueError, match="recording has 10 rows"):
        demonstrations.vision_view(short, LENGTH, DT, DELAY)
    with pytest.raises(ValueError, match="channel must be one of"):
        demonstrations.vision_view(short, LENGTH, DT, DELAY, channel="state")


def _record(condition, seed, balance, rmse=None, dagger=None):
    curves = {"balance_s": list(balance)}
    if rmse is not None:
        curves.update(rmse=list(rmse), nrmse=list(rmse), free_run_rmse=list(rmse), dagger_balance_s=list(dagger))
    return {"status": "ok", "condition": condition, "seed": seed, "curves": curves,
            "metrics": {"balance_s": balance[1]}}


def _rows(dynamic_balance, reactive_dagger_gain):
    rows = []
    for seed in range(4):
        for i, name in enumerate(dual.LEARNERS):
            # Each learner its own points and its own spread over the runs, so that paired
            # differences vary from run to run and no two points of the ranking coincide.
            jitter = 0.1 * seed * (1 + 0.5 * i)
            dynamic = name in ("n4sid", "hsepsr")
            balance = [b + 0.01 * i + jitter for b in (dynamic_balance if dynamic else (0.5, 0.6))]
            rmse = [r - 0.01 * i for r in ([0.2, 0.1] if dynamic else [0.4, 0.3])]  # lower where the balance is longer
            gain = 0.0 if dynamic else reactive_dagger_gain + jitter
            for channel in dual.CHANNELS:
                rows.append(_record(dual._condition_name(name, channel), seed, balance, rmse, [balance[1], balance[1] + gain]))
        rows.append(_record("recipe", seed, [60.0, 60.0]))
        rows.append(_record("demonstrator", seed, [60.0, 60.0]))
    return rows


def test_claims_are_computed_from_the_records():
    results = {c.id: c.evaluate(Records(EXPERIMENT, _rows((20.0, 40.0), 5.0))) for c in EXPERIMENT.claims}
    assert results["dual_dynamic_beats_reactive_closed_loop"]["verdict"] == "holds"
    assert results["dual_dagger_improves"]["verdict"] == "holds"
    assert results["dual_rmse_predicts_closed_loop"]["verdict"] == "holds"
    assert results["dual_rmse_predicts_closed_loop"]["measured"]["points"] == 8
    # Dynamic policies that balance shorter and DAgger that lowers the balance: those claims fail.
    results = {c.id: c.evaluate(Records(EXPERIMENT, _rows((0.1, 0.05), -1.0))) for c in EXPERIMENT.claims}
    assert results["dual_dynamic_beats_reactive_closed_loop"]["verdict"] == "fails"
    assert results["dual_dagger_improves"]["verdict"] == "fails"
    assert results["dual_rmse_predicts_closed_loop"]["verdict"] != "holds"
    # DAgger that changes nothing, beyond the runs' spread: the data leave its claim undecided, not failed.
    results = {c.id: c.evaluate(Records(EXPERIMENT, _rows((20.0, 40.0), -0.15))) for c in EXPERIMENT.claims}
    assert results["dual_dagger_improves"]["verdict"] == "undecided"


def test_the_observed_channel_is_smooth_enough_to_reward_copying_the_previous_action():
    """Why 000's teacher-forced score flatters a reactive policy on this channel: the observed
    acceleration is a smoothed signal (its estimate spans 15 frames), so the previous action
    alone predicts the next closely, where the person's commands (mostly 5-20 Hz) it does not."""
    setup = shared.run_setup(0)
    recording, _ = demonstrations.record_demonstration(setup, 10.0, 3)
    ratios = {}
    for channel in dual.CHANNELS:
        actions = demonstrations.vision_view(recording, setup["pole_length"], DT, DELAY, channel).actions
        ratios[channel] = np.sqrt(np.mean((actions[1:] - actions[:-1]) ** 2)) / actions.std()
    assert ratios["observed"] < 0.4 < 0.8 < ratios["commanded"], ratios
