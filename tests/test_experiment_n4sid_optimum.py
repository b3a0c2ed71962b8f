"""The n4sid-optimum experiment (experiments/n4sid_optimum.py): its optimum is the generating
policy's own predictor, and its claims are computed from the records and fail where they
should. The whole experiment at its quick scale is checked against golden curves
(test_golden.py)."""

from __future__ import annotations

import importlib

import numpy as np

from lab.harness import Records, get_experiment

EXPERIMENT = get_experiment("n4sid-optimum")
optimum = importlib.import_module("lab_experiments.n4sid_optimum")


def test_the_true_predictor_scores_the_optimum_and_an_estimate_does_not_beat_it():
    scale = EXPERIMENT.scale("quick")
    for condition in EXPERIMENT.conditions:
        curves = optimum.run(condition, 0, scale)["curves"]
        true = curves["rmse_ratio_true"][0]
        # 1000 test samples less the start-up: the realised optimum is 1 within sampling (~3 %).
        assert abs(true - 1.0) < 0.08, (condition.name, true)
        for name in optimum.ESTIMATORS:
            assert curves[f"rmse_ratio_{name}"][0] > true - 0.02, (condition.name, name, curves)


def _rows(lab_ratio: float, peer_ratio: float):
    rows = []
    for condition in EXPERIMENT.conditions:
        for seed in range(6):
            ratios = {name: 1.0 + 0.001 * seed for name in optimum.ESTIMATORS}
            ratios.update(lab=lab_ratio + 0.001 * seed, nfoursid=peer_ratio + 0.001 * seed)
            rows.append({"status": "ok", "condition": condition.name, "seed": seed,
                         "curves": {f"rmse_ratio_{n}": [r] for n, r in ratios.items()},
                         "metrics": {"order": 3.0, "true_order": 3.0, "predictor_radius": 0.5}})
    return rows


def test_claims_are_computed_from_the_records_and_can_fail():
    def verdicts(lab_ratio, peer_ratio):
        records = Records(EXPERIMENT, _rows(lab_ratio, peer_ratio))
        return {c.id: c.evaluate(records)["verdict"] for c in EXPERIMENT.claims}

    assert set(verdicts(1.01, 1.02).values()) == {"holds"}
    assert set(verdicts(1.2, 1.1).values()) == {"fails"}
    # The lab 0.5 % above nfoursid: inside the 1 % non-inferiority margin; 2 % above: outside it.
    assert verdicts(1.01, 1.005)["n4sid_not_worse_than_nfoursid"] == "holds"
    assert verdicts(1.02, 1.0)["n4sid_not_worse_than_nfoursid"] == "fails"
    aggregates = EXPERIMENT.aggregates(Records(EXPERIMENT, _rows(1.01, 1.02)))
    assert np.isclose(aggregates["rmse_over_optimum"]["open_loop"]["lab"]["worst"], 1.015)
