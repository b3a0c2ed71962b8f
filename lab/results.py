"""An experiment's records as pandas tables, for reading results without opening JSON.

``load(out, name)`` has one row per record in ``out/name/runs`` (the experiment, condition and
seed, the record's status, its state against the current code, every scalar metric, wall time
and peak memory); ``curves(out, name)`` has the long-form curves (condition, seed, trial,
metric, value), the rows of the experiment's ``curves.csv``. ``lab results NAME --out DIR``
prints the first, ``--csv`` writes it as ``records.csv`` beside ``curves.csv``. Reads records,
runs nothing::

    import lab.results
    table = lab.results.load("full_results", "slotcar")
    table.groupby("condition")["nrmse_hsepsr"].mean()  # REPORT.md's HSE-PSR over the mean baseline
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from lab.harness.aggregate import CURVE_COLUMNS, curve_rows
from lab.harness.registry import get_experiment
from lab.harness.status import RESTAMPED
from lab.harness.store import RunStore, is_restamped
from lab.harness.sweep import FRESH, MISSING, UNREADABLE, job_states

RECORD_COLUMNS = ("experiment", "condition", "seed", "status", "state", "code_fingerprint", "wall_time_s",
                  "peak_rss_mb")


def _experiment(name: str, learners: Sequence[str], learner_window: int):
    return get_experiment(name).with_learners(learners, learner_window)


def load(out: str | Path, name: str, *, quick: bool = False, seeds: int | None = None, learners: Sequence[str] = (),
         learner_window: int = 1) -> pd.DataFrame:
    """One row per record of experiment ``name`` in ``out`` at the full (or ``quick``) scale's
    seeds: ``RECORD_COLUMNS``, then every scalar metric of any record (NaN where a record lacks
    it or stored None). ``state`` is what ``lab status`` calls it: fresh, restamped (fresh by
    ``lab verify --restamp``), stale, failed or other scale; jobs with no record have no row.
    ``learners`` (and ``learner_window``): as given to ``lab run NAME --learner``, whose
    conditions' records join the table."""
    experiment = _experiment(name, learners, learner_window)
    scale = experiment.scale("quick" if quick else "full", seeds)
    rows, metrics = [], {}
    for job in job_states(experiment, scale, RunStore(Path(out) / name)):
        if job.state in (MISSING, UNREADABLE):
            continue
        record: dict[str, Any] = job.record or {}
        state = RESTAMPED if job.state == FRESH and is_restamped(record) else job.state
        values = {k: (float("nan") if v is None else v) for k, v in record.get("metrics", {}).items()
                  if v is None or isinstance(v, (int, float))}
        metrics.update(dict.fromkeys(values))
        rows.append({"experiment": name, "condition": job.condition, "seed": job.seed,
                     "status": record.get("status"), "state": state,
                     "code_fingerprint": record.get("code_fingerprint"), "wall_time_s": record.get("wall_time_s"),
                     "peak_rss_mb": record.get("peak_rss_mb"), **values})
    return pd.DataFrame(rows, columns=[*RECORD_COLUMNS, *metrics])


def curves(out: str | Path, name: str, *, quick: bool = False, seeds: int | None = None, learners: Sequence[str] = (),
           learner_window: int = 1) -> pd.DataFrame:
    """The long-form curves of every ok record: ``CURVE_COLUMNS`` (condition, seed, trial,
    metric, value), one row per value, in condition, seed, metric and trial order (``learners``
    as in ``load``)."""
    experiment = _experiment(name, learners, learner_window)
    scale = experiment.scale("quick" if quick else "full", seeds)
    rows = [row[:4] + [float(row[4])]
            for job in job_states(experiment, scale, RunStore(Path(out) / name))
            if job.record is not None and job.record.get("status") == "ok"
            for row in curve_rows(job.record)]
    return pd.DataFrame(rows, columns=list(CURVE_COLUMNS))


def write_csv(out: str | Path, name: str, *, quick: bool = False, seeds: int | None = None, learners: Sequence[str] = (),
              learner_window: int = 1) -> Path:
    """``load`` as ``out/name/records.csv`` (written atomically). The curves need no second file:
    ``lab run`` writes them as ``out/name/curves.csv``, the rows ``curves`` returns."""
    folder = Path(out) / name
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no records of {name} here; run `lab run {name} --out {out}` first")
    path, tmp = folder / "records.csv", folder / "records.csv.tmp"
    load(out, name, quick=quick, seeds=seeds, learners=learners, learner_window=learner_window).to_csv(tmp, index=False)
    tmp.replace(path)  # a reader never sees half a table
    return path
