"""Sweep scaling: one real experiment sweep on a Dask ``LocalCluster`` with 1 worker and with
2 workers (one thread each), interleaved, as ``lab run --scheduler`` runs it."""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
from pathlib import Path

from lab.harness import get_experiment
from lab.harness.bench import benchmark, headline_entry, repeats_for, side_by_side
from lab.harness.experiment import Scale
from lab.harness.sweep import run_sweep

EXPERIMENT = "cartpole-noise"  # the LQR expert under 5 noise levels: jobs of ~0.85 s at 2 x 30 s trials
# Rounds of ~13 s whose speed-ups spread over 1.37-2.03 on this 2-core VM (steal time): five
# rounds gave medians of 1.63, 1.57 and 1.72 in three runs of the same code; 15 narrow that.
SWEEP_REPEATS = 15


@benchmark("sweep-scaling", f"a {EXPERIMENT} sweep on a Dask LocalCluster: 1 worker vs 2 workers (1 thread each)")
def sweep_scaling(quick: bool) -> dict:
    """Both clusters are started before timing and kept up, so the rounds time the sweep
    (scheduling, job execution, shipping records back, writing them) and not cluster start-up;
    the warm-up round imports the lab in every worker (quick mode: none, two conditions, one
    seed; it shows the benchmark works, and its speed-up means nothing). Each round recomputes every job
    (``force``) into its own temporary folder."""
    from distributed import LocalCluster

    experiment = get_experiment(EXPERIMENT)
    if quick:  # two of the conditions (the workers load the whole experiment and find them)
        experiment = dataclasses.replace(experiment, conditions=tuple(experiment.conditions[:2]))
        scale = Scale("bench-quick", seeds=1, params={"trials": 1, "trial_seconds": 4.0})  # > the 2 s settling
    else:
        scale = Scale("bench", seeds=2, params={"trials": 2, "trial_seconds": 30.0})
    jobs = len(experiment.conditions) * scale.seeds
    job_seconds: list[float] = []
    with tempfile.TemporaryDirectory(prefix="lab-bench-sweep-") as tmp, \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as one, \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as two:

        def sweep(cluster, folder: str):
            def run():
                result = run_sweep(experiment, scale, Path(tmp) / folder, scheduler=cluster.scheduler_address,
                                   jobs=len(cluster.workers), force=True, progress=False)
                if result.failed:
                    raise RuntimeError(f"{len(result.failed)} job(s) failed: {result.failed[0].get('error')}")
                job_seconds.extend(r["wall_time_s"] for r in result.records)
            return run

        timing = side_by_side({"workers_1": sweep(one, "one"), "workers_2": sweep(two, "two")},
                              repeats=repeats_for(quick, full=SWEEP_REPEATS), warmup=0 if quick else 1)
    speedups = [a / b for a, b in zip(timing["times_s"]["workers_1"], timing["times_s"]["workers_2"])]
    mean_job = statistics.mean(job_seconds)
    timing.update(
        experiment=EXPERIMENT, scale=dict(scale.params), seeds=scale.seeds, jobs_per_sweep=jobs,
        mean_job_s=mean_job, speedup={"median": statistics.median(speedups), "min": min(speedups), "max": max(speedups)},
        headline={"sweep_scaling": headline_entry(
            speedups, target=">= 1.6", unit="x",
            note=(f"wall time of a {jobs}-job {EXPERIMENT} sweep (jobs of {mean_job:.2g} s on average) on a Dask "
                  f"LocalCluster, 1 worker over 2 workers (1 thread each), per interleaved round; the ideal on "
                  f"2 cores is 2"))},
    )
    return timing
