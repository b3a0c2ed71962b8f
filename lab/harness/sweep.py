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

import ast
import hashlib
import io
import json
import time
import tokenize
import traceback
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from lab.harness.experiment import Experiment, Scale
from lab.harness.registry import get_experiment, load_file
from lab.atomic_io import remove_partial_files
from lab.harness.store import RecordError, RunStore, jsonable


@dataclass(frozen=True)
class Job:
    """Everything a worker needs to run one job (picklable, small)."""

    experiment: str
    source_file: str
    condition: str
    seed: int
    scale: Scale


def code_text(source: bytes, filename: str) -> bytes:
    """The module's source as UTF-8 text without its docstrings, comments, trailing spaces and
    blank lines (those inside multi-line string literals are kept: they are data). Prose edits
    keep records fresh; formatting is code here (re-wrapping a line makes records stale). Text,
    not ``ast.dump``, whose form changes between Python versions."""
    encoding, _ = tokenize.detect_encoding(io.BytesIO(source).readline)  # "utf-8-sig" drops a BOM
    text = source.decode(encoding).replace("\r\n", "\n").replace("\r", "\n")
    rows = text.split("\n")  # not splitlines(): Python ends lines only at \n (and \r, gone above)
    lines = [row.encode() for row in rows]  # UTF-8 bytes: the unit of ast's column offsets
    tree = ast.parse(text, filename=filename)
    docstrings, spans, literal_rows = set(), [], set()  # spans: (row, byte, end row, end byte), rows from 1
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                docstrings.add(first.value)
                spans.append((first.lineno, first.col_offset, first.end_lineno, first.end_col_offset))
    for node in ast.walk(tree):
        if isinstance(node, (ast.Constant, ast.JoinedStr)) and node not in docstrings \
                and node.end_lineno > node.lineno:
            literal_rows.update(range(node.lineno, node.end_lineno))
    for token in tokenize.generate_tokens(io.StringIO(text).readline):
        if token.type == tokenize.COMMENT:  # tokenize counts characters, ast and the blanking bytes
            (row, col), (_, end_col) = token.start, token.end
            row_text = rows[row - 1]
            spans.append((row, len(row_text[:col].encode()), row, len(row_text[:end_col].encode())))
    for row, col, end_row, end_col in sorted(spans, reverse=True):  # from the end: offsets stay valid
        if row == end_row:
            lines[row - 1] = lines[row - 1][:col] + lines[row - 1][end_col:]
        else:
            lines[row - 1] = lines[row - 1][:col]
            lines[row:end_row - 1] = [b""] * (end_row - 1 - row)
            lines[end_row - 1] = lines[end_row - 1][end_col:]
    return b"\n".join(line if row in literal_rows else line.rstrip()
                      for row, line in enumerate(lines, 1) if row in literal_rows or line.strip())


def code_fingerprint(experiment: Experiment, condition: str) -> str:
    """Identifies what a record was computed by: the experiment module's code (docstrings and
    comments excluded), the condition's parameters and the lab's version. A record whose
    fingerprint differs is stale."""
    import lab

    path = experiment.source_file
    code = code_text(Path(path).read_bytes(), path) if path else b""
    params = json.dumps(dict(experiment.condition(condition).params), sort_keys=True, default=str)
    return hashlib.sha256(code + params.encode() + lab.__version__.encode()).hexdigest()[:16]


def _load(job: Job) -> Experiment:
    # A worker with its own checkout (a remote Dask cluster) may not have the parent's path.
    if job.source_file and Path(job.source_file).is_file():
        return load_file(Path(job.source_file))
    return get_experiment(job.experiment)


def execute_job(job: Job) -> dict[str, Any]:
    """Run one job and return its record; never raises (a failure is a record too)."""
    started = time.perf_counter()
    record: dict[str, Any] = {
        "experiment": job.experiment,
        "condition": job.condition,
        "seed": job.seed,
        "scale": job.scale.name,
        "scale_fingerprint": job.scale.fingerprint(),
    }
    try:
        experiment = _load(job)
        record["code_fingerprint"] = code_fingerprint(experiment, job.condition)
        result = experiment.run(experiment.condition(job.condition), job.seed, job.scale)
        if not isinstance(result, dict):
            raise TypeError(f"run() must return a dict record, got {type(result).__name__}")
        unknown = sorted(set(result) - {"curves", "metrics", "arrays"})
        if unknown:
            raise ValueError(f"run() returned unknown record keys {unknown}; use curves, metrics, arrays")
        record.update(status="ok", **jsonable(result))
    except Exception as exc:
        record.update(status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
    record["wall_time_s"] = time.perf_counter() - started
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
    from joblib import Parallel, delayed

    yield from Parallel(n_jobs=n_jobs, return_as="generator_unordered")(delayed(execute_job)(j) for j in jobs)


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
                job = by_key[future.key]
                yield {
                    "experiment": job.experiment, "condition": job.condition, "seed": job.seed,
                    "scale": job.scale.name, "scale_fingerprint": job.scale.fingerprint(), "status": "failed",
                    "error": f"worker lost: {type(exc).__name__}: {exc}", "traceback": traceback.format_exc(),
                    "wall_time_s": float("nan"),
                }
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


class ScaleMismatchError(ValueError):
    """The output folder holds records of another scale; overwriting them needs --force."""


def plan(experiment: Experiment, scale: Scale, store: RunStore, *, force: bool) -> tuple[list[Job], list[dict], list[str]]:
    """Which jobs still need running, and the finished records that can be kept.

    Records of another scale are never overwritten silently (a quick run must not destroy a
    full one): that raises ``ScaleMismatchError`` unless ``force``. Records computed by other
    code or condition parameters are stale and recomputed, with a warning.
    """
    todo, kept, notes = [], [], []
    for condition in experiment.conditions:
        current_code = code_fingerprint(experiment, condition.name)
        for seed in range(scale.seeds):
            try:
                record = store.read(condition.name, seed)
            except RecordError as exc:
                notes.append(f"{exc}; recomputing it")
                warnings.warn(notes[-1], stacklevel=2)
                record = None
            if record is not None and not force and record.get("scale_fingerprint") != scale.fingerprint():
                raise ScaleMismatchError(
                    f"{store.path(condition.name, seed)} was computed at scale {record.get('scale')!r} "
                    f"with other parameters; this run is {scale.name!r}. Use another --out, or --force to overwrite."
                )
            if record is not None and not force and record["status"] == "ok" \
                    and record.get("code_fingerprint") != current_code:
                notes.append(f"{store.path(condition.name, seed)}: computed by other code or condition "
                             "parameters; recomputing it")
                warnings.warn(notes[-1], stacklevel=2)
                record = None
            reusable = record is not None and not force and record["status"] == "ok"
            if reusable:
                kept.append(record)
            else:
                todo.append(Job(experiment.name, experiment.source_file, condition.name, seed, scale))
    return todo, kept, notes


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
    notes = []
    if store.runs.exists():
        stale = remove_partial_files(store.runs)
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
