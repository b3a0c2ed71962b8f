"""``lab run`` and ``lab reproduce``: a sweep, then its outputs, for one or all experiments."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lab.harness.aggregate import write_outputs
from lab.harness.experiment import Experiment, SettingError
from lab.harness.registry import get_experiment, list_experiments
from lab.harness.report import VERDICT_MARKS, claims_cell, decision_cell, learner_table, write_learners_report, write_report
from lab.harness.store import folder_lock
from lab.harness.sweep import SweepResult, run_sweep

DEFAULT_OUT = Path("results")


def run_experiment(
    experiment: Experiment | str,
    *,
    quick: bool = False,
    seeds: int | None = None,
    out_dir: Path = DEFAULT_OUT,
    jobs: int = 1,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = True,
    settings: dict[str, Any] | None = None,
    learners: Sequence[str] = (),
    learner_window: int = 1,
) -> tuple[dict[str, Any], SweepResult]:
    """Sweep every job not yet recorded, then write curves.csv, figures and metrics.json.
    ``learners``: specs of learners from outside the lab, each scored as one more condition
    beside the experiment's own (``Experiment.with_learners``, ``learner_window`` the window of
    a scikit-learn regressor)."""
    if isinstance(experiment, str):
        experiment = get_experiment(experiment)
    experiment = experiment.with_learners(learners, learner_window)
    scale = experiment.scale("quick" if quick else "full", seeds, settings)
    with folder_lock(Path(out_dir) / experiment.name):  # the sweep and the outputs it writes: one run at a time
        result = run_sweep(experiment, scale, out_dir, jobs=jobs, scheduler=scheduler, force=force, progress=progress)
        metrics = write_outputs(experiment, scale, result.records, out_dir, wall_time_s=result.wall_time_s,
                                notes=result.notes, jobs_run=result.ran)
    return metrics, result


def summary_line(metrics: dict[str, Any], result: SweepResult, out_dir: Path) -> str:
    return (
        f"{metrics['experiment']}: ran {result.ran} job(s), kept {result.skipped} recorded, "
        f"{len(result.failed)} failed; claims (holds / fails / undecided) {claims_cell(metrics['claims'])}; "
        f"outputs in {Path(out_dir) / metrics['experiment']}"
    )


def reproduce(*, quick: bool, out_dir: Path = DEFAULT_OUT, seeds: int | None = None, jobs: int = 1,
              scheduler: str | None = None, force: bool = False, progress: bool = True,
              names: Sequence[str] | None = None) -> tuple[Path, bool]:
    """Run every registered experiment (or those in ``names``) and write REPORT.md; True if
    no job failed."""
    all_metrics, ok = [], True
    experiments = list_experiments() if names is None else [get_experiment(n) for n in names]
    for experiment in experiments:
        metrics, result = run_experiment(experiment, quick=quick, seeds=seeds, out_dir=out_dir, jobs=jobs,
                                         scheduler=scheduler, force=force, progress=progress)
        print(summary_line(metrics, result, out_dir))
        all_metrics.append(metrics)
        ok &= not result.failed
    return write_report(all_metrics, out_dir), ok


def add_run_arguments(parser: argparse.ArgumentParser, *, learners: bool = True) -> None:
    """The options of ``lab run`` (``learners``: with ``--learner``, which ``lab reproduce`` has not)."""
    parser.add_argument("--quick", action="store_true", help="the small, honest scale (tests, first looks)")
    parser.add_argument("--seeds", type=int, default=None, help="number of seeds (default: the scale's)")
    parser.add_argument("--jobs", type=int, default=1, help="parallel worker processes (joblib) or Dask workers")
    parser.add_argument("--scheduler", default=None,
                        help="run on Dask: tcp://HOST:PORT of a running scheduler, or local-cluster")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: results)")
    parser.add_argument("--force", action="store_true", help="recompute jobs that are already recorded")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                        help="change one of the experiment's settings (lab list shows them), e.g. --set vision=rendered")
    if learners:
        add_learner_arguments(parser)


def add_learner_arguments(parser: argparse.ArgumentParser) -> None:
    """``--learner`` and ``--learner-window``: of ``lab run``, and of ``lab status`` and ``lab
    results``, which judge and read the records of the learners given."""
    parser.add_argument("--learner", action="append", default=[], metavar="SPEC", dest="learners",
                        help="your own policy learner, scored beside the experiment's on the same seeds and data: "
                             "package.module:Name or path/to/file.py:Name, a class with fit/reset/act/observe or a "
                             "scikit-learn regressor (repeatable; slotcar, moth, arm-pole-dual)")
    parser.add_argument("--learner-window", type=int, default=1, metavar="K",
                        help="a regressor given with --learner sees the K latest observations and K previous "
                             "actions (default 1: 000's reactive inputs)")


def cli_run(name: str, args: argparse.Namespace) -> int:
    settings = {}
    for pair in args.settings:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"lab run: --set expects KEY=VALUE, got {pair!r}")
        settings[key] = value
    try:
        metrics, result = run_experiment(name, quick=args.quick, seeds=args.seeds, out_dir=args.out, jobs=args.jobs,
                                         scheduler=args.scheduler, force=args.force, progress=not args.no_progress,
                                         settings=settings, learners=args.learners,
                                         learner_window=args.learner_window)
    except SettingError as error:  # refused before any job ran
        raise SystemExit(f"lab run: {error}") from None
    print(summary_line(metrics, result, args.out))
    for claim in metrics["claims"]:
        print(f"  {VERDICT_MARKS[claim['verdict']]} {claim['id']}: {decision_cell(claim)}; measured {claim['measured']}")
    if args.learners:
        for error in metrics["figure_errors"]:
            print(f"  output failed: {error}", file=sys.stderr)
        if metrics.get("learners"):
            print("\n".join(learner_table(metrics["learners"])))
            print(f"report with your learners beside the lab's: {write_learners_report(metrics, args.out)}")
    for failure in result.failed:
        print(f"  FAILED {failure['condition']} seed {failure['seed']}: {failure.get('error')}", file=sys.stderr)
    return 1 if result.failed else 0


def experiment_script_main(experiment_name: str, argv: Sequence[str] | None = None) -> int:
    """``python experiments/<name>.py [--quick] ...`` does what ``lab run <name>`` does."""
    parser = argparse.ArgumentParser(prog=f"experiments/{experiment_name}", description=f"run {experiment_name}")
    add_run_arguments(parser)
    return cli_run(experiment_name, parser.parse_args(argv))
