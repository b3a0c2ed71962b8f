"""From job records to ``curves.csv``, ``metrics.json`` and the claims.

``Records`` is what figures and claims read: per condition, the metrics and curves of the
successful seeds, as numpy arrays. Confidence intervals are 95 % Student-t intervals of the
mean over seeds; rates of counted events use Wilson score intervals (``proportion_ci``).
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import sys
from collections.abc import Collection, Iterator, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from lab.harness.experiment import Experiment, Scale
from lab.atomic_io import write_text_atomic
from lab.harness.stats import mean_ci, median_ci, proportion_ci
from lab.harness.store import is_restamped, write_json_atomic

CURVE_COLUMNS = ("condition", "seed", "trial", "metric", "value")


class Records:
    """The records of a sweep, grouped by condition (successful jobs only, seed order)."""

    def __init__(self, experiment: Experiment, records: Sequence[dict[str, Any]], *, out_dir: Path | None = None):
        self.experiment = experiment
        self.out_dir = None if out_dir is None else Path(out_dir)  # the folder of every experiment's records
        self.all = list(records)
        self.ok = [r for r in self.all if r["status"] == "ok"]
        self.failed = [r for r in self.all if r["status"] != "ok"]
        present = {r["condition"] for r in self.ok}
        self.conditions = [c.name for c in experiment.conditions if c.name in present]

    def sibling(self, name: str) -> Records | None:
        """The records of experiment ``name`` in the same results folder (a claim that compares
        two experiments reads them), or None when that experiment has no records there."""
        from lab.harness.registry import get_experiment
        from lab.harness.store import RunStore

        if self.out_dir is None:
            return None
        other = get_experiment(name)
        store = RunStore(self.out_dir / name)
        rows = [store.read(c.name, int(p.stem)) for c in other.conditions
                for p in (store.runs / c.name).glob("*.json") if p.stem.isdigit()]
        rows = sorted((r for r in rows if r is not None), key=lambda r: r["seed"])
        return Records(other, rows, out_dir=self.out_dir) if rows else None

    def of(self, condition: str) -> list[dict[str, Any]]:
        if condition not in {c.name for c in self.experiment.conditions}:
            raise KeyError(f"no condition {condition!r} in {self.experiment.name!r}")
        return [r for r in self.ok if r["condition"] == condition]

    def seeds(self, condition: str) -> list[int]:
        return [r["seed"] for r in self.of(condition)]

    def metric(self, condition: str, name: str) -> np.ndarray:
        """One value per successful seed."""
        rows = self.of(condition)
        if not rows:
            raise ValueError(f"no successful runs of condition {condition!r}")
        return np.array([float("nan") if r["metrics"][name] is None else r["metrics"][name] for r in rows])

    def paired(self, a: str, b: str, metric: str) -> tuple[np.ndarray, np.ndarray]:
        """``metric`` of conditions ``a`` and ``b`` over the seeds both ran, in seed order (for a
        paired test: a seed's conditions share its draws)."""
        va, vb = (dict(zip(self.seeds(c), self.metric(c, metric))) for c in (a, b))
        seeds = sorted(set(va) & set(vb))
        return np.array([va[s] for s in seeds]), np.array([vb[s] for s in seeds])

    def curve(self, condition: str, metric: str) -> np.ndarray:
        """``(seeds, trials)``; shorter curves are padded with NaN."""
        rows = [np.asarray(r["curves"][metric], dtype=np.float64) for r in self.of(condition)]
        if not rows:
            raise ValueError(f"no successful runs of condition {condition!r}")
        out = np.full((len(rows), max(len(c) for c in rows)), np.nan)
        for i, c in enumerate(rows):
            out[i, : len(c)] = c
        return out

    def arrays(self, condition: str, name: str) -> list[np.ndarray]:
        return [np.asarray(r["arrays"][name]) for r in self.of(condition)]

    def metric_names(self) -> list[str]:
        names: dict[str, None] = {}
        for r in self.ok:
            names.update(dict.fromkeys(r.get("metrics", {})))
        return list(names)


def curves_csv(records: Records) -> str:
    """The tidy long table, ordered by condition, seed, metric, trial (independent of the
    order jobs finished in); values in full precision (``repr``)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CURVE_COLUMNS)
    for condition in records.conditions:
        for record in records.of(condition):
            writer.writerows(curve_rows(record))
    return buffer.getvalue()


def curve_rows(record: dict[str, Any]) -> Iterator[list[Any]]:
    """A record's curves as curves.csv's rows (condition, seed, trial, metric, value)."""
    for metric, values in record.get("curves", {}).items():
        for trial, value in enumerate(values):
            yield [record["condition"], record["seed"], trial, metric, repr(float(value))]


def read_curves_csv(path: Path) -> dict[tuple[str, int, int, str], float]:
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != CURVE_COLUMNS:
            raise ValueError(f"{path}: expected columns {CURVE_COLUMNS}, got {reader.fieldnames}")
        return {
            (row["condition"], int(row["seed"]), int(row["trial"]), row["metric"]): float(row["value"])
            for row in reader
        }


def environment_info() -> dict[str, Any]:
    """Versions and machine, so a result can be traced to what produced it."""
    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    import lab

    return {
        "versions": {
            "lab": lab.__version__,
            "python": sys.version.split()[0],
            **{d: version(d) for d in ("mujoco", "numpy", "scipy", "gymnasium", "control", "casadi", "dm-control")},
            # what a user's learner most likely runs on (lab run --learner; not a dependency of the lab)
            "scikit-learn": version("scikit-learn"),
        },
        "machine": {
            "platform": platform.platform(),
            "machine": platform.machine(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
        },
    }


def summarise(records: Records, conditions: Sequence[str] | None = None) -> dict[str, Any]:
    """Per condition, the number of seeds and, for every scalar metric, the median with its
    order-statistic interval and the mean with its t interval, and how many runs had it NaN
    (``missing``: left out of both). A metric with infinite values
    (a censored "not reached") has no mean: the mean of the runs that got there would hide the
    others. A metric whose every value is 0 or 1 is an indicator (a run collided, dropped the
    pole): its mean is a rate, with the Wilson interval, which stays inside [0, 1] (a t interval
    of 0/1 values crosses 0 at 2 of 10). ``conditions``: those to summarise (default: every
    condition with records)."""
    summary: dict[str, Any] = {}
    for condition in conditions if conditions is not None else records.conditions:
        block: dict[str, Any] = {"seeds": len(records.of(condition))}
        for name in records.metric_names():
            if all(name in r.get("metrics", {}) for r in records.of(condition)):
                block[name] = summary_of(records.metric(condition, name))
        summary[condition] = block
    return summary


def summary_of(values: np.ndarray) -> dict[str, Any]:
    """One metric over runs, as ``summarise`` gives it (its docstring)."""
    median = median_ci(values)
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    if median["infinite"]:
        out = median
    elif finite.size and np.all((finite == 0) | (finite == 1)):
        out = {**proportion_ci(int(finite.sum()), int(finite.size)), **median}
    else:
        out = {**mean_ci(values), **median}
    # NaN ("not computed") values are left out of both: say how many, not just a smaller n
    out["missing"] = int(np.count_nonzero(np.isnan(np.asarray(values, dtype=np.float64))))
    return out


def learner_rows(records: Records, learners: Sequence[str], condition: str, scores: Sequence[str], *,
                 rates: Collection[str] = ()) -> list[dict[str, Any]]:
    """The learner table of an experiment whose records name each score by learner
    (``<score>_<learner>``): ``learners`` from ``condition``'s records, then each added
    condition's learner (named as its condition) from its own; a score a learner's runs lack
    (DAgger, run for some learners only) is left out of its row. ``rates``: the scores that are
    0/1 per run (``learner_row``)."""
    def row(name: str, source: str, where: str) -> dict[str, Any]:
        runs = records.of(where)
        return learner_row(name, source, {score: records.metric(where, f"{score}_{name}") for score in scores
                                          if runs and all(f"{score}_{name}" in r["metrics"] for r in runs)},
                           rates=rates)

    rows = [row(name, "lab", condition) for name in learners]
    added = [c for c in records.experiment.added_conditions if records.of(c.name)]
    return rows + [row(c.name, c.params["learner"], c.name) for c in added]


def learner_row(learner: str, source: str, scores: dict[str, np.ndarray], *,
                rates: Collection[str] = (), medians: Collection[str] = ()) -> dict[str, Any]:
    """A row of an experiment's learner table: ``learner``, where it comes from (``"lab"`` or
    its spec), and each score over runs: a rate (``rates``: 1 for a run where it happened) with
    its Wilson interval; the median with its order-statistic interval for ``medians`` (a score
    whose diverged runs would swamp a mean) and where a run has it infinite (not reached); else
    the mean with its t interval. Stated, not guessed from the values as ``summary_of`` does: a
    ratio to the mean baseline is 1 in every run, and is no rate."""
    def summary(name: str, values: np.ndarray) -> dict[str, Any]:
        values = np.asarray(values, dtype=np.float64)
        if name in rates:
            done = values[~np.isnan(values)]
            return proportion_ci(int(done.sum()), int(done.size))
        return median_ci(values) if name in medians or np.isinf(values).any() else mean_ci(values)

    runs = {len(values) for values in scores.values()}
    return {"learner": learner, "source": source, "runs": max(runs, default=0),
            "scores": {name: summary(name, values) for name, values in scores.items()}}


def runs_block(experiment: Experiment, scale: Scale, records: Records) -> dict[str, Any]:
    """How many runs each condition has, against the scale's own seed count, with a sentence
    that says it plainly: a sweep cut down with ``--seeds`` must not pass for the scale's
    protocol (at the full scale, the paper's)."""
    per_condition = {c.name: len(records.of(c.name)) for c in experiment.conditions}
    default = experiment.scales[scale.name].seeds
    failed = len(records.failed)
    if set(per_condition.values()) == {scale.seeds}:
        statement = f"{scale.seeds} runs per condition"
    else:
        statement = ("runs per condition: " + ", ".join(f"{c} {n}" for c, n in per_condition.items())
                     + f" of {scale.seeds} seeds")
    statement += f" ({f'{failed} job(s) failed; ' if failed else ''}{scale.name} scale: {default})"
    if scale.seeds < default:
        statement += f"; reduced with --seeds {scale.seeds}"
        if scale.name == "full":
            statement += ": not the full-scale protocol"
    elif scale.seeds > default:
        statement += f"; more with --seeds {scale.seeds}"
    return {"per_condition": per_condition, "seeds": scale.seeds, "scale_seeds": default,
            "reduced": scale.seeds < default, "statement": statement}


def write_outputs(
    experiment: Experiment,
    scale: Scale,
    records_list: Sequence[dict[str, Any]],
    out_dir: Path,
    *,
    wall_time_s: float,
    notes: Sequence[str] = (),
    jobs_run: int | None = None,
) -> dict[str, Any]:
    """Write curves.csv, the figures and metrics.json under ``out_dir/NAME``; return the metrics.
    ``wall_time_s`` is the sweep's, which ran ``jobs_run`` of the jobs (the rest were kept)."""
    root = Path(out_dir) / experiment.name
    records = Records(experiment, records_list, out_dir=Path(out_dir))
    write_text_atomic(root / "curves.csv", curves_csv(records))
    figures, figure_errors = [], []
    for make_figure in experiment.figures:
        try:
            figures += [str(Path(p).relative_to(root)) for p in make_figure(records, root)]
        except Exception as exc:  # a figure that cannot be drawn is reported, not fatal
            figure_errors.append(f"{getattr(make_figure, '__name__', 'figure')}: {type(exc).__name__}: {exc}")
    learners = None
    if experiment.learner_table is not None:
        try:
            learners = experiment.learner_table(records)
        except Exception as exc:  # like a figure: reported, not fatal
            figure_errors.append(f"learner_table: {type(exc).__name__}: {exc}")
    # The experiment's own conditions, and apart from them those lab run --learner added: a
    # user's learner's name can never hide (or be hidden by) the experiment's own numbers.
    added = [c.name for c in experiment.added_conditions if c.name in records.conditions]
    metrics_block = summarise(records, [c for c in records.conditions if c not in added])
    if experiment.aggregates is not None:
        extra = experiment.aggregates(records)
        clash = sorted(set(extra) & set(metrics_block))
        if clash:
            raise ValueError(f"experiment {experiment.name!r}: aggregates {clash} would hide the conditions' own metrics")
        metrics_block.update(extra)
    metrics = {
        "experiment": experiment.name,
        "figure": experiment.figure,
        "description": experiment.description,
        "scale": {"name": scale.name, "seeds": scale.seeds, **dict(scale.params)},
        "runs": runs_block(experiment, scale, records),
        "jobs": {"total": len(records.all), "ok": len(records.ok), "failed": len(records.failed)},
        # how the ok records came by the current code fingerprint: computed by it, or re-stamped after
        # lab verify --restamp recomputed a sample identically
        "provenance": {"computed": sum(not is_restamped(r) for r in records.ok),
                       "restamped": sum(is_restamped(r) for r in records.ok)},
        "failed_jobs": [
            {"condition": r["condition"], "seed": r["seed"], "error": r.get("error", "")} for r in records.failed
        ],
        "metrics": metrics_block,
        "claims": [c.evaluate(records) for c in experiment.claims],
        **({"learners": learners} if learners is not None else {}),
        **({"added_metrics": summarise(records, added)} if added else {}),
        "figures": figures,
        "figure_errors": figure_errors,
        "notes": list(notes),
        "wall_time_s": wall_time_s,
        # jobs lost with a Dask worker have no time (NaN): they add nothing
        "job_time_s": float(np.nansum([r.get("wall_time_s") or 0.0 for r in records.all])),
        # the largest worker peak RSS any record saw (records from before it was kept have none)
        "peak_rss_mb": max((r["peak_rss_mb"] for r in records.all if r.get("peak_rss_mb")), default=None),
        "jobs_run": jobs_run,
        **environment_info(),
    }
    metrics["reproduce_wall_s"] = _reproduce_wall_s(root / "metrics.json", metrics)
    write_json_atomic(root / "metrics.json", metrics, strict=True)
    return metrics


def _reproduce_wall_s(path: Path, metrics: dict[str, Any]) -> float | None:
    """The wall time of the last sweep that ran every job: this one's if it did; kept from the
    previous ``metrics.json`` when this one ran none (outputs written again from the same
    records); None once only part of the jobs were rerun (no sweep ran them all together)."""
    if metrics["jobs_run"] == metrics["jobs"]["total"]:
        return metrics["wall_time_s"]
    if metrics["jobs_run"] != 0:
        return None
    try:
        previous = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if previous.get("scale") != metrics["scale"] or previous.get("jobs", {}).get("total") != metrics["jobs"]["total"]:
        return None  # the earlier sweep ran another set of jobs (e.g. another --seeds)
    if previous.get("reproduce_wall_s") is not None:
        return float(previous["reproduce_wall_s"])
    if previous.get("jobs_run") is not None and previous.get("jobs_run") == previous["jobs"]["total"]:
        return float(previous["wall_time_s"])  # written before reproduce_wall_s was kept
    return None
