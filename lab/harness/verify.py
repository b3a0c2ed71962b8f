"""Spot checks: recompute some stored records and compare them with what is stored, bit for bit.

A refactor that should change no number is shown to change none by recomputing a few jobs of
an output folder (``full_results``, say) and comparing their ``curves``, ``metrics`` and
``arrays`` exactly (the JSON values, so floats to the last bit). Nothing is written: the
stored records stay as they are whatever the outcome.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lab.harness.experiment import Experiment
from lab.harness.store import RunStore, jsonable
from lab.harness.sweep import Job, execute_job

COMPARED = ("curves", "metrics", "arrays")  # what a job computed (not its timing or stamps)


@dataclass
class SpotCheck:
    condition: str
    seed: int
    identical: bool
    differences: list[str] = field(default_factory=list)  # "curves.time_up[12]: 31.2 stored, 31.3 now"


def _differences(stored: Any, now: Any, where: str) -> Iterator[str]:
    if isinstance(stored, dict) and isinstance(now, dict):
        for key in sorted(set(stored) | set(now)):
            if key not in now or key not in stored:
                yield f"{where}.{key}: {'missing now' if key not in now else 'not stored'}"
            else:
                yield from _differences(stored[key], now[key], f"{where}.{key}")
    elif isinstance(stored, list) and isinstance(now, list):
        if len(stored) != len(now):
            yield f"{where}: {len(stored)} values stored, {len(now)} now"
        for i, (a, b) in enumerate(zip(stored, now)):
            yield from _differences(a, b, f"{where}[{i}]")
    elif stored != now and not (isinstance(stored, float) and isinstance(now, float) and math.isnan(stored)
                                and math.isnan(now)):
        yield f"{where}: {stored!r} stored, {now!r} now"


def spot_check(experiment: Experiment, out_dir: Path, *, seeds: Sequence[int] = (0,), jobs: int = 1,
               conditions: Sequence[str] | None = None) -> list[SpotCheck]:
    """Recompute the stored records of ``seeds`` for every condition (or ``conditions``) of
    ``experiment`` under ``out_dir/NAME`` at the scale they were stored at, and compare."""
    store = RunStore(Path(out_dir) / experiment.name)
    names = list(conditions) if conditions else [c.name for c in experiment.conditions]
    todo: list[tuple[Job, dict]] = []
    for name in names:
        experiment.condition(name)  # KeyError naming the known conditions
        for seed in seeds:
            record = store.read(name, seed)
            if record is None or record.get("status") != "ok":
                raise ValueError(f"{store.path(name, seed)}: no finished record to check against")
            scale_name = record.get("scale")
            scale = experiment.scale(scale_name)
            if record.get("scale_fingerprint") != scale.fingerprint():
                raise ValueError(f"{store.path(name, seed)}: stored at other {scale_name!r} scale parameters than "
                                 "the experiment's now; a spot check compares like with like")
            todo.append((Job(experiment.name, experiment.source_file, name, seed, scale), record))
    if jobs > 1:
        from joblib import Parallel, delayed

        fresh = Parallel(n_jobs=jobs)(delayed(execute_job)(job) for job, _ in todo)
    else:
        fresh = [execute_job(job) for job, _ in todo]
    checks = []
    for (job, stored), now in zip(todo, fresh):
        if now["status"] != "ok":
            checks.append(SpotCheck(job.condition, job.seed, False, [f"recomputation failed: {now.get('error')}"]))
            continue
        diffs = [d for key in COMPARED for d in _differences(jsonable(stored.get(key)), jsonable(now.get(key)), key)]
        checks.append(SpotCheck(job.condition, job.seed, not diffs, diffs))
    return checks
