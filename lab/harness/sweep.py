"""Running every (condition, seed) job of an experiment, resumably, on one of three engines.

- ``jobs == 1``: in this process, one job after the other;
- ``jobs > 1``: joblib worker processes (loky) on this machine;
- ``scheduler="tcp://host:port"`` or ``"local-cluster"``: a Dask distributed cluster (the
  engine for more than one machine; Slurm or Kubernetes clusters from dask-jobqueue /
  dask-kubernetes expose the same address and need no change here).

Workers only compute; this process writes each record the moment its job finishes, so the
store has one writer and a remote cluster needs no shared file system. A job that raises is
recorded as failed with its traceback and the sweep goes on.
"""

from __future__ import annotations

import ctypes
import os
import resource
import signal
import sys
import time
import traceback
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from lab.harness.aggregate import environment_info
from lab.harness.blas import one_blas_thread
from lab.harness.experiment import Condition, Experiment, Scale
from lab.harness.fingerprint import JobCode, changed_parts, job_code
from lab.harness.registry import get_experiment, load_file
from lab.atomic_io import remove_partial_files
from lab.harness.store import RecordError, RunStore, check_record, folder_lock, jsonable


@dataclass(frozen=True)
class Job:
    """Everything a worker needs to run one job (picklable, small); ``sweep_pid`` is the
    process that runs the sweep and writes the records."""

    experiment: str
    source_file: str
    condition: str
    seed: int
    scale: Scale
    sweep_pid: int = field(default_factory=os.getpid)
    added_conditions: tuple[Condition, ...] = ()  # the experiment's conditions beyond its own (lab run --learner)


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _exit_with_the_sweep(sweep_pid: int) -> None:
    """In a joblib (loky) worker of the sweep's process, ask Linux to kill this process when its
    parent goes: a sweep killed by SIGKILL cannot shut its workers down, and an orphaned worker
    would compute for nobody (its records are written by the parent). Linux sends the signal
    when the *thread* that started the worker exits; loky starts workers from the main thread
    and from its executor's manager thread, both alive as long as the pool. A no-op off Linux."""
    if os.getppid() != sweep_pid or not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        done = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return
    if done and os.getppid() != sweep_pid:  # the parent died before the request took hold
        os._exit(1)


def _execute_in_worker(job: Job) -> dict[str, Any]:
    """``execute_job`` in a joblib worker, which dies with the sweep's process."""
    _exit_with_the_sweep(job.sweep_pid)
    return execute_job(job)


def _load(job: Job) -> Experiment:
    # A worker with its own checkout (a remote Dask cluster) may not have the parent's path.
    if job.source_file and Path(job.source_file).is_file():
        experiment = load_file(Path(job.source_file))
    else:
        experiment = get_experiment(job.experiment)
    return experiment.with_conditions(job.added_conditions)


def _compute(job: Job, record: dict[str, Any]) -> dict[str, Any]:
    """The job's result; stamps ``record`` with the code that computes it first."""
    experiment = _load(job)
    code, params = job_code(experiment), experiment.condition(job.condition).params
    record["code_fingerprint"] = code.fingerprint(params)
    record["code_parts"] = code.parts(params)  # so that a stale record can say what changed
    record["versions"] = environment_info()["versions"]  # third-party code is not fingerprinted: say which ran
    result = experiment.run(experiment.condition(job.condition), job.seed, job.scale)
    if not isinstance(result, dict):
        raise TypeError(f"run() must return a dict record, got {type(result).__name__}")
    unknown = sorted(set(result) - {"curves", "metrics", "arrays"})
    if unknown:
        raise ValueError(f"run() returned unknown record keys {unknown}; use curves, metrics, arrays")
    return result


def execute_job(job: Job) -> dict[str, Any]:
    """Run one job and return its record; never raises (a failure is a record too)."""
    started = time.perf_counter()
    record: dict[str, Any] = {
        "experiment": job.experiment,
        "condition": job.condition,
        "seed": job.seed,
        "scale": job.scale.name,
        "scale_fingerprint": job.scale.fingerprint(),
        "scale_params": jsonable(dict(job.scale.params)),  # what a scale mismatch names
    }
    try:
        with one_blas_thread():  # the same numbers whatever the environment's thread settings
            result = _compute(job, record)
        record.update(status="ok", **jsonable(result))
        # what the store would refuse on reading, refused now: the job fails once, saying why
        check_record(record, f"job {job.condition}/{job.seed}")
        short = _short_curve(record, job.scale)
        if short is not None:
            raise RecordError(f"job {job.condition}/{job.seed}: {short}")
    except Exception as exc:
        record.update(status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
    record["wall_time_s"] = time.perf_counter() - started
    # The worker's peak resident memory so far (Linux reports KiB): an upper bound on this job's.
    record["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return record


@dataclass
class SweepResult:
    experiment: Experiment
    scale: Scale
    records: list[dict[str, Any]]  # every job of the sweep, in condition then seed order
    ran: int
    skipped: int
    wall_time_s: float
    notes: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r["status"] != "ok"]


def _serial(jobs: list[Job]) -> Iterator[dict[str, Any]]:
    for job in jobs:
        yield execute_job(job)


def _joblib(jobs: list[Job], n_jobs: int) -> Iterator[dict[str, Any]]:
    """The jobs on joblib's loky process pool. A worker that dies (SIGTERM, SIGKILL, the OOM
    killer) breaks the pool and loses every job not finished yet, its neighbours' too: the lost
    jobs go round again on a fresh pool, and those lost a second time one by one, alone, so
    that a job lost alone is the one that killed its worker. It is recorded as failed (the next
    run retries it); the others' records are kept."""
    from concurrent.futures import BrokenExecutor, as_completed

    from joblib.externals.loky import get_reusable_executor
    from joblib.externals.loky.process_executor import TerminatedWorkerError

    lost = (TerminatedWorkerError, BrokenExecutor)
    todo = list(jobs)
    for workers in (n_jobs, n_jobs, 1):  # every job; those lost, on a fresh pool; those lost again, alone
        again: list[Job] = []
        for batch in ([todo] if workers > 1 else [[j] for j in todo]):  # alone: one job per fresh pool
            executor = get_reusable_executor(max_workers=workers)
            futures = {executor.submit(_execute_in_worker, job): job for job in batch}
            try:
                for future in as_completed(futures):
                    job = futures[future]
                    try:
                        yield future.result()
                    except lost as exc:
                        if workers > 1:
                            again.append(job)
                        else:
                            yield _lost_record(job, exc)
            finally:  # interrupted (Ctrl-C, the caller stopped reading): start nothing more
                for future in futures:
                    future.cancel()
        todo = again
        if not todo:
            return


def _lost_record(job: Job, exc: BaseException) -> dict[str, Any]:
    """The failed record of a job whose worker process died under it."""
    return {"experiment": job.experiment, "condition": job.condition, "seed": job.seed, "scale": job.scale.name,
            "scale_fingerprint": job.scale.fingerprint(), "scale_params": jsonable(dict(job.scale.params)),
            "status": "failed", "error": f"worker lost: {type(exc).__name__}: {exc}",
            "traceback": "".join(traceback.format_exception(exc)), "wall_time_s": float("nan")}


def _dask(jobs: list[Job], scheduler: str, n_jobs: int) -> Iterator[dict[str, Any]]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler == "local-cluster":
        cluster = LocalCluster(n_workers=max(1, n_jobs), threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = client.map(execute_job, jobs, pure=False)
        by_key = {f.key: j for f, j in zip(futures, jobs)}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # the worker itself died: record it against its job
                yield _lost_record(by_key[future.key], exc)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


class ScaleMismatchError(ValueError):
    """The output folder holds records of another scale; overwriting them needs --force."""


FRESH, STALE, MISSING, FAILED = "fresh", "stale", "missing", "failed"
UNREADABLE, OTHER_SCALE = "unreadable", "other-scale"


@dataclass(frozen=True)
class JobState:
    """What the store holds for one job, judged against the current code and scale: ``FRESH``
    (an ok record of this code and scale), ``STALE`` (an ok record computed by other code or
    condition parameters), ``MISSING`` (no record), ``FAILED`` (a failed record),
    ``UNREADABLE`` (a file that is not a usable record) or ``OTHER_SCALE`` (a record of another
    scale). ``detail`` says why, for the last four; ``changed`` lists the parts of the code a
    stale record differs in (None if the record predates per-part stamps)."""

    condition: str
    seed: int
    state: str
    path: Path
    record: dict[str, Any] | None = None
    detail: str = ""
    changed: tuple[str, ...] | None = None


def job_states(experiment: Experiment, scale: Scale, store: RunStore, code: JobCode | None = None) -> list[JobState]:
    """The state of every job of ``experiment`` at ``scale`` in ``store`` (condition then seed
    order); reads records, writes nothing."""
    code = job_code(experiment) if code is None else code
    states = []
    for condition in experiment.conditions:
        fingerprint, parts = code.fingerprint(condition.params), code.parts(condition.params)
        for seed in range(scale.seeds):
            path = store.path(condition.name, seed)
            try:
                record = store.read(condition.name, seed)
            except RecordError as exc:
                states.append(JobState(condition.name, seed, UNREADABLE, path, detail=str(exc)))
                continue
            short = _short_curve(record, scale)
            if record is None:
                states.append(JobState(condition.name, seed, MISSING, path))
            elif short is not None:
                states.append(JobState(condition.name, seed, UNREADABLE, path, detail=f"{path}: {short}"))
            elif record.get("scale_fingerprint") != scale.fingerprint():
                states.append(JobState(condition.name, seed, OTHER_SCALE, path, record,
                                       detail=f"computed at scale {record.get('scale')!r} with other parameters"))
            elif record["status"] != "ok":
                states.append(JobState(condition.name, seed, FAILED, path, record, detail=str(record.get("error", ""))))
            elif record.get("code_fingerprint") != fingerprint:
                changed = changed_parts(record.get("code_parts"), parts)
                states.append(JobState(condition.name, seed, STALE, path, record,
                                       changed=None if changed is None else tuple(changed)))
            else:
                states.append(JobState(condition.name, seed, FRESH, path, record))
    return _refuse_odd_records(states)


def _names(record: dict[str, Any]) -> tuple[frozenset, frozenset]:
    return frozenset(record["curves"]), frozenset(record["metrics"])


def _refuse_odd_records(states: list[JobState]) -> list[JobState]:
    """A fresh record whose curve or metric names differ from those of most of its condition's
    fresh records (more than half agree) lost or gained an entry: it is refused as damaged (a
    record without one of the curves would be aggregated as if the condition had fewer runs)."""
    by_condition: dict[str, list[JobState]] = {}
    for s in states:
        if s.state == FRESH:
            by_condition.setdefault(s.condition, []).append(s)
    odd: dict[tuple[str, int], str] = {}
    for group in by_condition.values():
        counts: dict[tuple[frozenset, frozenset], int] = {}
        for s in group:
            counts[_names(s.record)] = counts.get(_names(s.record), 0) + 1
        common, n = max(counts.items(), key=lambda item: item[1])
        if 2 * n <= len(group):
            continue  # no majority to judge by
        for s in group:
            curves, metrics = _names(s.record)
            if (curves, metrics) != common:
                missing = sorted((common[0] - curves) | (common[1] - metrics))
                extra = sorted((curves - common[0]) | (metrics - common[1]))
                odd[(s.condition, s.seed)] = (f"{s.path}: has {'no ' + ', '.join(map(repr, missing)) if missing else ''}"
                                              f"{' and ' if missing and extra else ''}"
                                              f"{'unexpected ' + ', '.join(map(repr, extra)) if extra else ''}"
                                              f", unlike the other {n} records of condition {s.condition!r}")
    return [JobState(s.condition, s.seed, UNREADABLE, s.path, detail=odd[(s.condition, s.seed)])
            if (s.condition, s.seed) in odd else s for s in states]


def _short_curve(record: dict[str, Any] | None, scale: Scale) -> str | None:
    """What is wrong with an ok record's curves at ``scale``, or None: a scale with ``trials``
    runs that many trials, and every curve of its records has one point per trial (a record
    whose curves are cut short would be aggregated on fewer points)."""
    trials = scale.params.get("trials")
    if record is None or record.get("status") != "ok" or not isinstance(trials, int) or isinstance(trials, bool):
        return None
    if record.get("scale_fingerprint") != scale.fingerprint():
        return None  # another scale's record: judged as such
    for name, curve in record["curves"].items():
        if len(curve) != trials:
            return f"curves[{name!r}] has {len(curve)} points, but the scale runs {trials} trials"
    return None


def _parameter_difference(record: dict[str, Any], scale: Scale) -> str:
    """Which scale parameters (the experiment's settings among them) differ between a record and
    ``scale``, e.g. ``vision: recorded 'rendered', now 'fast'``."""
    recorded = record.get("scale_params")
    if not isinstance(recorded, dict):
        return "the record predates naming them"
    now = jsonable(dict(scale.params))
    keys = sorted(set(recorded) | set(now))
    differing = [f"{k}: recorded {recorded.get(k, '(none)')!r}, now {now.get(k, '(none)')!r}" for k in keys
                 if recorded.get(k) != now.get(k)]
    return "; ".join(differing) or f"scale name: recorded {record.get('scale')!r}, now {scale.name!r}"


def plan(experiment: Experiment, scale: Scale, store: RunStore, *, force: bool) -> tuple[list[Job], list[dict], list[str]]:
    """Which jobs still need running, and the finished records that can be kept.

    Records of another scale are never overwritten silently (a quick run must not destroy a
    full one): that raises ``ScaleMismatchError`` unless ``force``. Records computed by other
    code or condition parameters are stale and recomputed, with one warning per change naming
    what changed (when the records say) and the jobs it stales.
    """
    states = job_states(experiment, scale, store)
    other = next((s for s in states if s.state == OTHER_SCALE), None)
    if other is not None and not force:
        raise ScaleMismatchError(
            f"{other.path} was computed at scale {other.record.get('scale')!r} with other parameters "
            f"({_parameter_difference(other.record, scale)}); this run is {scale.name!r}. Run with those settings "
            "again, use another --out, or --force to overwrite."
        )
    todo, kept, notes = [], [], []
    stale_by_change: dict[tuple[str, ...] | None, list[JobState]] = {}
    for s in states:
        if s.state == UNREADABLE:
            notes.append(f"{s.detail}; recomputing it")
            warnings.warn(notes[-1], stacklevel=2)
        elif s.state == STALE and not force:
            stale_by_change.setdefault(s.changed, []).append(s)
        if s.state == FRESH and not force:
            kept.append(s.record)
        else:
            todo.append(Job(experiment.name, experiment.source_file, s.condition, s.seed, scale,
                            added_conditions=experiment.added_conditions))
    for changed, group in stale_by_change.items():  # one warning per change, not one per file
        what = "" if changed is None else f" (changed: {', '.join(changed)})"
        notes.append(f"{store.root / 'runs'}: {len(group)} record(s) computed by other code or condition "
                     f"parameters{what}; recomputing {_job_list(group)}")
        warnings.warn(notes[-1], stacklevel=2)
    return todo, kept, notes


def _job_list(states: list[JobState]) -> str:
    """The jobs of ``states`` as ``condition/seeds``, seeds in runs: ``ridge/0-9, kernel/3``."""
    seeds: dict[str, list[int]] = {}
    for s in states:
        seeds.setdefault(s.condition, []).append(s.seed)
    parts = []
    for condition, numbers in seeds.items():
        runs, start = [], None
        numbers = sorted(numbers)
        for i, n in enumerate(numbers):
            start = n if start is None else start
            if i + 1 == len(numbers) or numbers[i + 1] != n + 1:
                runs.append(str(n) if n == start else f"{start}-{n}")
                start = None
        parts.append(f"{condition}/{','.join(runs)}")
    return ", ".join(parts)


def run_sweep(
    experiment: Experiment,
    scale: Scale,
    out_dir: Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = True,
) -> SweepResult:
    """Run the jobs of ``experiment`` at ``scale`` not yet recorded under ``out_dir/NAME``."""
    if jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {jobs}")
    started = time.perf_counter()
    store = RunStore(Path(out_dir) / experiment.name)
    with folder_lock(store.root):
        return _run_locked(experiment, scale, store, started, jobs=jobs, scheduler=scheduler, force=force,
                           progress=progress)


def _run_locked(experiment: Experiment, scale: Scale, store: RunStore, started: float, *, jobs: int,
                scheduler: str | None, force: bool, progress: bool) -> SweepResult:
    notes = []
    if store.root.exists():  # under the folder's lock, every partial file is a dead writer's
        stale = remove_partial_files(store.root)
        if stale:
            notes.append(f"removed {stale} partial file(s) left by an interrupted sweep")
    todo, kept, plan_notes = plan(experiment, scale, store, force=force)
    notes += plan_notes
    engine: Iterable[dict[str, Any]]
    if not todo:
        engine = iter(())
    elif scheduler:
        engine = _dask(todo, scheduler, jobs)
    elif jobs > 1:
        engine = _joblib(todo, jobs)
    else:
        engine = _serial(todo)
    finished = list(kept)
    failed = 0
    bar = tqdm(total=len(todo), desc=experiment.name, unit="job", disable=not progress or not todo, leave=True)
    with bar:
        for record in engine:
            store.write(record)  # the moment it finishes
            finished.append(record)
            failed += record["status"] != "ok"
            bar.set_postfix(done=len(finished) - len(kept), failed=failed, refresh=False)
            bar.update(1)
    order = {(c.name, s): i for i, (c, s) in enumerate((c, s) for c in experiment.conditions for s in range(scale.seeds))}
    finished.sort(key=lambda r: order[(r["condition"], r["seed"])])
    return SweepResult(experiment, scale, finished, ran=len(todo), skipped=len(kept),
                       wall_time_s=time.perf_counter() - started, notes=notes)
