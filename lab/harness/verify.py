"""Spot checks and re-stamps: recompute a sample of stored records, compare them bit for bit,
and, for a change meant to move no number, re-stamp the rest instead of recomputing them.

A refactor that should change no number is shown to change none by recomputing jobs of an
output folder (``full_results``, say) and comparing their ``curves``, ``metrics`` and ``arrays``
exactly (the JSON values, so floats to the last bit). ``spot_check`` writes nothing.

``restamp`` goes one step further. When every record of the sample is identical, it writes the
recomputed sample (computed by the current code, so fresh without a mark) and gives every other
stale record the current code fingerprint, with a ``restamped`` mark saying from which
fingerprint, on which verified records and when. Any difference refuses: nothing is written,
and the refusal names the record and the first value that differs. A later recompute (a stale
record's, or ``--force``) writes a new record without the mark.

The sample (``verification_sample``) is drawn from the stale records when there are any (they
are what a re-stamp vouches for), else from the fresh ones:

- one record of every condition and of every code that stamped it (a condition whose records
  carry two old fingerprints is two changes to vouch for): every condition's code path,
  the slowest condition's included;
- then more, until at least ``SAMPLE_FRACTION`` of the experiment's records are recomputed,
  taken from the conditions in turn, cheapest first by recorded wall time. The coverage above
  guards the code paths; the extra records guard against a seed-dependent difference, which
  cheap records show as well as dear ones.

Within a group the lowest seeds are taken first (seed 0 is the one every earlier note checked).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from lab.harness.experiment import Experiment, Scale
from lab.harness.fingerprint import job_code
from lab.harness.store import RESTAMP_KEY, RunStore, folder_lock, is_restamped, jsonable
from lab.harness.sweep import FRESH, STALE, Job, JobState, execute_job, job_states

COMPARED = ("curves", "metrics", "arrays")  # what a job computed (not its timing or stamps)
SAMPLE_FRACTION = 0.10  # of the experiment's records, recomputed before a re-stamp


@dataclass
class SpotCheck:
    condition: str
    seed: int
    identical: bool
    differences: list[str] = field(default_factory=list)  # "curves.time_up[12]: 31.2 stored, 31.3 now"
    record: dict[str, Any] | None = field(default=None, repr=False)  # the recomputed record


@dataclass
class Restamp:
    """What ``restamp`` did: the checks of its sample, and what it wrote (nothing if refused)."""

    checks: list[SpotCheck]
    restamped: list[Path] = field(default_factory=list)
    rewritten: list[Path] = field(default_factory=list)  # the sample, recomputed by the current code
    refused: str = ""  # why nothing was written, naming the record and its first difference

    @property
    def ok(self) -> bool:
        return not self.refused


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


def verification_sample(states: Sequence[JobState], *, fraction: float = SAMPLE_FRACTION) -> list[JobState]:
    """The records to recompute (module docstring): from the stale ``states`` if any, else from
    the fresh ones; one of every (condition, stored fingerprint), then the cheapest conditions'
    next seeds in turn until ``fraction`` of all ``states`` are in the sample."""
    pool = [s for s in states if s.state == STALE] or [s for s in states if s.state == FRESH]
    if not pool:
        return []
    pool = sorted(pool, key=lambda s: s.seed)
    groups: dict[tuple[str, str], list[JobState]] = {}
    for s in pool:
        groups.setdefault((s.condition, str(s.record.get("code_fingerprint"))), []).append(s)
    chosen = {id(g[0]): g[0] for g in groups.values()}
    wanted = min(len(pool), max(len(chosen), math.ceil(fraction * len(states))))
    by_condition: dict[str, list[JobState]] = {}
    for s in pool:
        if id(s) not in chosen:
            by_condition.setdefault(s.condition, []).append(s)

    def cost(condition: str) -> float:
        times = [float(s.record["wall_time_s"]) for s in pool if s.condition == condition
                 and isinstance(s.record.get("wall_time_s"), (int, float)) and math.isfinite(s.record["wall_time_s"])]
        return statistics.median(times) if times else math.inf

    order = sorted(by_condition, key=lambda c: (cost(c), c))
    while len(chosen) < wanted:
        for condition in order:
            if by_condition[condition] and len(chosen) < wanted:
                s = by_condition[condition].pop(0)
                chosen[id(s)] = s
    rank = {(s.condition, s.seed): i for i, s in enumerate(states)}
    return sorted(chosen.values(), key=lambda s: rank[(s.condition, s.seed)])


def _stored_scale(experiment: Experiment, record: dict[str, Any], where: Path) -> Scale:
    scale = experiment.scale(record.get("scale"))
    if record.get("scale_fingerprint") != scale.fingerprint():
        raise ValueError(f"{where}: stored at other {record.get('scale')!r} scale parameters than "
                         "the experiment's now; a spot check compares like with like")
    return scale


def _recompute(experiment: Experiment, todo: Sequence[tuple[Job, dict[str, Any]]], jobs: int) -> list[SpotCheck]:
    if jobs > 1 and len(todo) > 1:
        from joblib import Parallel, delayed

        fresh = Parallel(n_jobs=jobs)(delayed(execute_job)(job) for job, _ in todo)
    else:
        fresh = [execute_job(job) for job, _ in todo]
    checks = []
    for (job, stored), now in zip(todo, fresh):
        if now["status"] != "ok":
            checks.append(SpotCheck(job.condition, job.seed, False, [f"recomputation failed: {now.get('error')}"], now))
            continue
        diffs = [d for key in COMPARED for d in _differences(jsonable(stored.get(key)), jsonable(now.get(key)), key)]
        checks.append(SpotCheck(job.condition, job.seed, not diffs, diffs, now))
    return checks


def _records_scale(experiment: Experiment, store: RunStore) -> Scale:
    """The scale of the ok records under ``store`` (one scale; refused if they mix scales)."""
    names = set()
    for condition in experiment.conditions:
        for path in sorted((store.runs / condition.name).glob("*.json")):
            if path.stem.isdigit():
                record = store.read(condition.name, int(path.stem))
                if record is not None and record["status"] == "ok":
                    names.add(record.get("scale"))
    if not names:
        raise ValueError(f"{store.runs}: no finished record to check against")
    if len(names) > 1:
        raise ValueError(f"{store.runs}: records of scales {sorted(map(str, names))}; verify one scale at a time")
    return experiment.scale(names.pop())


def spot_check(experiment: Experiment, out_dir: Path, *, seeds: Sequence[int] | None = None, jobs: int = 1,
               conditions: Sequence[str] | None = None) -> list[SpotCheck]:
    """Recompute stored records of ``experiment`` under ``out_dir/NAME`` at the scale they were
    stored at and compare; writes nothing. With ``seeds``, those seeds of every condition (or of
    ``conditions``); without, the ``verification_sample`` of those conditions' records."""
    store = RunStore(Path(out_dir) / experiment.name)
    if seeds is None:
        return _recompute(experiment, _sample_jobs(experiment, store, conditions)[1], jobs)
    names = list(conditions) if conditions else [c.name for c in experiment.conditions]
    todo: list[tuple[Job, dict]] = []
    for name in names:
        experiment.condition(name)  # KeyError naming the known conditions
        for seed in seeds:
            record = store.read(name, seed)
            if record is None or record.get("status") != "ok":
                raise ValueError(f"{store.path(name, seed)}: no finished record to check against")
            scale = _stored_scale(experiment, record, store.path(name, seed))
            todo.append((Job(experiment.name, experiment.source_file, name, seed, scale), record))
    return _recompute(experiment, todo, jobs)


def _sample_jobs(experiment: Experiment, store: RunStore,
                 conditions: Sequence[str] | None = None) -> tuple[list[JobState], list[tuple[Job, dict]]]:
    """The job states at the records' scale (of ``conditions``, default all) and the jobs of
    their verification sample."""
    for name in conditions or ():
        experiment.condition(name)  # KeyError naming the known conditions
    scale = _records_scale(experiment, store)
    states = [s for s in job_states(experiment, scale, store, job_code(experiment))
              if not conditions or s.condition in conditions]
    sample = verification_sample(states)
    if not sample:
        raise ValueError(f"{store.runs}: no fresh or stale record of the {scale.name!r} scale's parameters to "
                         "recompute (lab status names what is there)")
    return states, [(Job(experiment.name, experiment.source_file, s.condition, s.seed, scale), s.record)
                    for s in sample]


def restamp(experiment: Experiment, out_dir: Path, *, jobs: int = 1, conditions: Sequence[str] | None = None,
            now: datetime | None = None) -> Restamp:
    """Recompute the verification sample of ``experiment``'s records under ``out_dir/NAME``
    (of ``conditions`` only, when given: a change that moves one condition's numbers leaves the
    others to re-stamp); if every one is identical, write the recomputed ones and re-stamp the
    other stale records with the current code fingerprint (module docstring); else write
    nothing and say why."""
    store = RunStore(Path(out_dir) / experiment.name)
    with folder_lock(store.root):  # no lab run may write records while they are judged and re-stamped
        states, todo = _sample_jobs(experiment, store, conditions)
        stale = [s for s in states if s.state == STALE]
        checks = _recompute(experiment, todo, jobs)
        result = Restamp(checks)
        for (job, _), check in zip(todo, checks):
            if not check.identical:
                result.refused = f"{store.path(job.condition, job.seed)}: {check.differences[0]}"
                return result
        code = job_code(experiment)
        for (job, _), check in zip(todo, checks):
            expected = code.fingerprint(experiment.condition(job.condition).params)
            if check.record.get("code_fingerprint") != expected:  # the code changed while the sample ran
                result.refused = (f"{store.path(job.condition, job.seed)}: recomputed by code of fingerprint "
                                  f"{check.record.get('code_fingerprint')}, but the code's is {expected} now")
                return result
        if not stale:
            return result  # nothing to vouch for: the fresh records were checked, none is rewritten
        verified = [f"{c.condition}/{c.seed}" for c in checks]
        at = (now or datetime.now(timezone.utc)).isoformat(timespec="seconds")
        for check in checks:
            result.rewritten.append(store.write(check.record))
        sampled = {(c.condition, c.seed) for c in checks}
        for s in stale:
            if (s.condition, s.seed) in sampled:
                continue
            params = experiment.condition(s.condition).params
            old = s.record
            computed = old[RESTAMP_KEY]["computed_fingerprint"] if is_restamped(old) else old.get("code_fingerprint")
            record = {**old, "code_fingerprint": code.fingerprint(params), "code_parts": code.parts(params),
                      RESTAMP_KEY: {"from_fingerprint": old.get("code_fingerprint"),
                                    "computed_fingerprint": computed, "verified": verified, "at": at}}
            result.restamped.append(store.write(record))
    return result
