"""The moth experiment's own measures (experiments/moth.py): path divergence, the error through
the test trial, and its claims computed from records (the cross-experiment one reads the
slotcar's records beside them, or says they are absent). The whole experiment at its quick
scale is checked against golden curves (test_golden.py)."""

from __future__ import annotations

import importlib
import json

import numpy as np
import pytest

from lab.harness import Records, get_experiment

EXPERIMENT = get_experiment("moth")
moth = importlib.import_module("lab_experiments.moth")


def test_path_divergence_is_the_mean_distance_at_equal_times_over_the_shorter_path():
    a = np.column_stack([np.arange(10.0), np.zeros(10)])
    b = a[:6] + [0.0, 2.0]  # two metres to the side, and stopped early (a collision)
    assert moth.path_divergence(a, b) == pytest.approx(2.0)
    assert moth.path_divergence(a, a) == 0.0


def test_windowed_rmse_covers_the_trial_window_by_window():
    truth = np.zeros(50)
    predicted = np.concatenate([np.ones(20), np.zeros(20), 3 * np.ones(10)])
    assert moth.windowed_rmse(predicted, truth, 20) == [1.0, 0.0, 3.0]


def _row(seed: int, rmse: dict[str, float], experiment: str = "moth") -> dict:
    metrics = {f"rmse_{n}": v for n, v in rmse.items()}
    metrics.update({f"nrmse_{n}": v / rmse["mean"] for n, v in rmse.items()})
    return {"experiment": experiment, "condition": "demonstration", "seed": seed, "status": "ok",
            "metrics": metrics, "curves": {}}


MOTH_RMSE = {"mean": 1.0, "ridge": 0.7, "kernel": 0.65, "n4sid": 0.8, "hsepsr": 0.5}


def _jittered(seed: int, rmse: dict[str, float], runs: int = 6) -> dict[str, float]:
    """``rmse`` for run ``seed`` of ``runs``, HSE-PSR's and the kernel's moved apart by a little
    that sums to 0 over the runs (the means stay ``rmse``'s): a test needs runs that vary."""
    step = 0.005 * (seed - (runs - 1) / 2)
    return {**rmse, "hsepsr": rmse["hsepsr"] + step, "kernel": rmse["kernel"] - step}


def _claims(rows, out_dir=None) -> dict:
    records = Records(EXPERIMENT, rows, out_dir=out_dir)
    return {c.id: c.evaluate(records) for c in EXPERIMENT.claims}


def test_hsepsr_best_needs_a_fifth_below_the_runner_up():
    holds = _claims([_row(s, _jittered(s, MOTH_RMSE)) for s in range(6)])["moth_hsepsr_best"]
    assert holds["verdict"] == "holds" and holds["measured"]["runner_up"] == "kernel"
    assert holds["measured"]["hsepsr_over_runner_up"] == pytest.approx(0.5 / 0.65)
    assert holds["decision"]["interval"][1] < 0.8  # the bootstrap interval of the ratio, below the margin
    close = _claims([_row(s, _jittered(s, {**MOTH_RMSE, "hsepsr": 0.6})) for s in range(6)])["moth_hsepsr_best"]
    assert close["verdict"] == "fails"  # lowest, but only 8 % below kernel: the interval lies above 0.8


def test_harder_than_slotcar_reads_the_slotcar_records_beside_them(tmp_path):
    rows = [_row(s, _jittered(s, MOTH_RMSE)) for s in range(6)]
    absent = _claims(rows, out_dir=tmp_path)["moth_harder_than_slotcar"]
    assert absent["verdict"] == "undecided" and absent["holds"] is None and "no slotcar records" in absent["error"]
    runs = tmp_path / "slotcar" / "runs" / "demonstration"
    runs.mkdir(parents=True)
    for seed in range(3):  # the slotcar's best learner at 0.4 of its mean baseline (0.39-0.41)
        (runs / f"{seed}.json").write_text(json.dumps(
            _row(seed, {"mean": 10.0, "ridge": 6.0, "kernel": 5.5, "n4sid": 4.5, "hsepsr": 3.9 + 0.1 * seed},
                 "slotcar")))
    found = _claims(rows, out_dir=tmp_path)["moth_harder_than_slotcar"]
    assert found["verdict"] == "holds"  # the moth's best (hsepsr) at 0.5 of its baseline
    assert found["measured"]["slotcar_best"] == "hsepsr" and found["measured"]["slotcar_best_nrmse"] == pytest.approx(0.4)
    assert found["measured"]["slotcar_runs"] == 3
    easier = _claims([_row(s, _jittered(s, {**MOTH_RMSE, "hsepsr": 0.3})) for s in range(6)], out_dir=tmp_path)
    assert easier["moth_harder_than_slotcar"]["verdict"] == "fails"


def test_saccade_phases_mark_the_edges_where_the_command_jumps():
    rotation = np.array([0.1, 0.0, 2.8, 2.9, 2.7, 2.8, 0.1, 0.2, -2.9, -2.8, 0.0])
    assert list(moth.saccade_phases(rotation)) == [
        "steering", "steering", "saccade_edge", "saccade_middle", "saccade_middle", "saccade_edge", "saccade_edge",
        "steering", "saccade_edge", "saccade_edge", "saccade_edge"]


def test_error_by_phase_puts_a_late_saccade_onsets_error_on_the_edge():
    rotation = np.array([0.0] * 10 + [2.8] * 6 + [0.0] * 10)
    late = rotation.copy()
    late[10] = 0.0  # a policy that sees the saccade one step late
    row = _row(0, {n: 1.0 for n in moth.LEARNERS})
    row["arrays"] = {"test_rotation": rotation.tolist(), **{f"predicted_{n}": late.tolist() for n in moth.LEARNERS}}
    phases = moth.error_by_phase(Records(EXPERIMENT, [row]))
    assert phases["ridge"]["saccade_edge"]["share_of_squared_error"]["mean"] == pytest.approx(1.0)
    assert phases["share_of_steps"]["saccade_edge"]["mean"] == pytest.approx(3 / 26)
