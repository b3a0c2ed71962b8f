"""The experiment harness: registry, resumable sweeps (local processes or Dask), result
store, aggregation with confidence intervals, claims, figures, report, golden curves and
benchmarks. Nothing below this package knows about files, seed lists or plots."""

from lab.harness.aggregate import Records, mean_ci, proportion_ci, write_outputs
from lab.harness.experiment import Claim, Condition, Experiment, GoldenTolerance, Scale, claim
from lab.harness.registry import get_experiment, list_experiments
from lab.harness.sweep import SweepResult, run_sweep

__all__ = [
    "Claim",
    "Condition",
    "Experiment",
    "GoldenTolerance",
    "Records",
    "Scale",
    "SweepResult",
    "claim",
    "get_experiment",
    "list_experiments",
    "mean_ci",
    "proportion_ci",
    "run_sweep",
    "write_outputs",
]
