"""The arm-pole-gain-margin experiment's pieces (experiments/arm_pole_gain_margin.py): the gain
error reaches the arm and not the policy, the channel's gain is recovered from a known filter,
a gain window is read as stated, and the claims are computed from records. The experiment at
its quick scale is checked against golden curves (test_golden.py)."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import scipy.signal

from lab.harness import Records, get_experiment
from lab.policy import Policy

EXPERIMENT = get_experiment("arm-pole-gain-margin")
margin = importlib.import_module("lab_experiments.arm_pole_gain_margin")
DT = 1.0 / 60.0


class _Recorder(Policy):
    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def act(self, observation):
        return np.array([1.0, -2.0])

    def observe(self, action):
        self.seen.append(np.asarray(action))


def test_the_gain_error_scales_the_command_and_the_policy_believes_it_was_obeyed():
    inner = _Recorder()
    policy = margin.GainError(inner, 0.5)
    command = policy.act(np.zeros(3))
    np.testing.assert_array_equal(command, [0.5, -1.0])
    policy.observe(command)  # the arm executed the scaled command
    np.testing.assert_array_equal(inner.seen[-1], [1.0, -2.0])  # the policy sees what it issued


def test_the_channel_gain_of_a_known_filter_is_recovered():
    rng = np.random.default_rng(0)
    commands = rng.standard_normal((6000, 2))
    f, h = margin.channel_gain(commands, 0.7 * commands, DT)
    np.testing.assert_allclose(h, 0.7, rtol=1e-9)
    smoothed = scipy.signal.savgol_filter(commands, 15, 2, axis=0)  # zero phase: |H| is its frequency response
    f, h = margin.channel_gain(commands, smoothed, DT)
    response = np.abs(scipy.signal.freqz(scipy.signal.savgol_coeffs(15, 2), worN=f, fs=1.0 / DT)[1])
    band = f < 20.0
    np.testing.assert_allclose(h[band], response[band], atol=0.03)
    assert h[np.argmin(np.abs(f - 1.0))] > 0.95 and h[np.argmin(np.abs(f - 8.0))] < 0.6


@pytest.mark.parametrize("balanced, expected", [
    ([False, True, True, True, False], 0.7),  # the window around 1 reaches down to 0.7
    ([True, False, True, True, True], 0.9),  # a gap below: the window stops at it
    ([True, True, True, False, True], 1.0),  # 0.9 fails: the window is gain 1 alone
    ([True, True, True, True, True], 0.5),
    ([True, True, False, True, True], np.nan),  # gain 1 itself fails: no window
])
def test_the_lowest_gain_is_the_lower_edge_of_the_window_around_one(balanced, expected):
    gains = [0.5, 0.7, 1.0, 0.9, 1.5]  # unsorted on purpose
    assert margin.lowest_gain(gains, balanced) == pytest.approx(expected, nan_ok=True)


def _rows(copy_lowest, recipe_lowest, channel, observed_rescued):
    rows = []
    for seed, (c, r, ch, rescued) in enumerate(zip(copy_lowest, recipe_lowest, channel, observed_rescued)):
        for name, lowest, some in (("n4sid_commanded", c, 1.0), ("recipe", r, 1.0), ("n4sid_observed", None, rescued)):
            rows.append({"status": "ok", "condition": name, "seed": seed,
                         "curves": {"balance_s": [1.0, 60.0 if some else 1.0], "channel_gain": [ch]},
                         "metrics": {"lowest_gain": lowest, "channel_gain_in_band": ch, "balances_at_some_gain": some}})
    return rows


def test_claims_are_computed_from_the_records():
    ids = [c.id for c in EXPERIMENT.claims]

    def verdicts(rows):
        return {c.id: c.evaluate(Records(EXPERIMENT, rows))["verdict"] for c in EXPERIMENT.claims}

    # Every one of 5 runs for each claim: the 95 % Clopper-Pearson interval of 5/5, [0.48, 1], holds 0.8.
    holding = _rows([0.9] * 5, [0.5] * 5, [0.8] * 5, [0.0] * 5)
    assert set(verdicts(holding).values()) == {"undecided"}, ids
    # A copy as tolerant as the recipe, a channel inside the copy's window, a gain that rescues: 0 of 5
    # runs each, an interval [0, 0.52] wholly below 0.8: all fail.
    failing = _rows([0.5] * 5, [0.5] * 5, [0.95] * 5, [1.0] * 5)
    assert set(verdicts(failing).values()) == {"fails"}, ids
    # A copy that does not balance even at gain 1 counts against it, never for it.
    unbalanced = verdicts(_rows([None] * 5, [0.5] * 5, [0.8] * 5, [0.0] * 5))
    assert unbalanced["gain_recipe_wider_margin_than_copy"] == "undecided"  # 5 of 5 runs
    assert unbalanced["gain_channel_below_copy_window"] == "fails"  # 0 of 5 runs
    # 20 of 20 runs decide it: the interval [0.83, 1] lies above 0.8.
    assert set(verdicts(_rows([0.9] * 20, [0.5] * 20, [0.8] * 20, [0.0] * 20)).values()) == {"holds"}, ids
