"""Records as tables (lab.results, `lab results`): one row per record with its state, every scalar
metric and the numbers REPORT.md shows recomputed from it; the long-form curves are curves.csv's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import lab.results
from lab.cli import main
from lab.harness.aggregate import read_curves_csv
from lab.harness.runner import run_experiment

ROOT = Path(__file__).resolve().parents[1]


def test_a_quick_sweep_reads_back_as_one_row_per_record_and_its_curves(tmp_path, toy_experiments):
    metrics, _ = run_experiment("toy-sweep", quick=True, out_dir=tmp_path, progress=False)
    table = lab.results.load(tmp_path, "toy-sweep", quick=True)
    assert list(table.columns[:len(lab.results.RECORD_COLUMNS)]) == list(lab.results.RECORD_COLUMNS)
    assert {"final", "pid"} <= set(table.columns) and len(table) == 8  # 2 conditions x 4 seeds
    assert set(table.state) == {"fresh"} and set(table.status) == {"ok"}
    for condition, mean in table.groupby("condition")["final"].mean().items():
        assert mean == pytest.approx(metrics["metrics"][condition]["final"]["mean"], rel=1e-12)
    curves = lab.results.curves(tmp_path, "toy-sweep", quick=True)
    assert list(curves.columns) == ["condition", "seed", "trial", "metric", "value"] and len(curves) == 8 * 5
    stored = read_curves_csv(tmp_path / "toy-sweep" / "curves.csv")
    assert {(r.condition, r.seed, r.trial, r.metric): r.value for r in curves.itertuples()} == stored


def test_the_table_says_which_records_the_current_code_would_recompute(tmp_path, toy_experiments):
    run_experiment("toy-sweep", quick=True, out_dir=tmp_path, progress=False)
    path = tmp_path / "toy-sweep" / "runs" / "up" / "2.json"
    record = json.loads(path.read_text())
    record["code_fingerprint"] = "0" * 16
    path.write_text(json.dumps(record))
    (tmp_path / "toy-sweep" / "runs" / "flat" / "0.json").unlink()
    table = lab.results.load(tmp_path, "toy-sweep", quick=True)
    assert len(table) == 7  # the missing job has no row
    assert table.set_index(["condition", "seed"]).loc[("up", 2), "state"] == "stale"


def test_a_committed_report_number_is_recomputed_from_the_table():
    table = lab.results.load(ROOT / "full_results", "slotcar")
    metrics = json.loads((ROOT / "full_results" / "slotcar" / "metrics.json").read_text())
    assert len(table) == 10 and set(table.state) <= {"fresh", "restamped"}
    assert table["nrmse_hsepsr"].mean() == pytest.approx(metrics["metrics"]["demonstration"]["nrmse_hsepsr"]["mean"],
                                                          rel=1e-12)


def test_lab_results_csv_writes_the_table_and_refuses_a_folder_without_records(tmp_path, toy_experiments, capsys):
    run_experiment("toy-sweep", quick=True, out_dir=tmp_path, progress=False)
    assert main(["results", "toy-sweep", "--quick", "--out", str(tmp_path), "--csv"]) == 0
    written = pd.read_csv(tmp_path / "toy-sweep" / "records.csv")
    expected = lab.results.load(tmp_path, "toy-sweep", quick=True)
    assert list(written.columns) == list(expected.columns)
    assert np.allclose(written["final"], expected["final"], rtol=1e-15)
    assert main(["results", "toy-sweep", "--quick", "--out", str(tmp_path)]) == 0
    assert "8 record(s)" in capsys.readouterr().out
    assert main(["results", "toy-sweep", "--out", str(tmp_path / "elsewhere"), "--csv"]) == 2
    assert "no records of toy-sweep" in capsys.readouterr().err
