"""Golden regression tests: every number the claims read, at the quick scale.

The quick scale of each experiment, with its fixed seeds, gives records; their golden table
(``golden_table``) is committed as ``tests/golden/<name>.csv``: curves.csv's rows (one per
trial of a curve), then each record's scalar metrics (trial ``-1``), then the arrays the
experiment names in ``golden_arrays`` (``arrays/NAME/SHAPE``, trial = flat index). So the
claims and aggregates can be computed from the golden file alone (``records_from_golden``;
``tests/test_golden.py`` checks that they are, which is how a number a claim reads cannot be
left unguarded). ``compare`` lists every (condition, seed, trial, metric) that moved beyond the
experiment's ``GoldenTolerance``, or appeared, or vanished. ``lab golden update NAME`` rewrites
the file deliberately (review the diff before committing).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import csv
import io
import math
from typing import Any

import numpy as np

from lab.harness.aggregate import CURVE_COLUMNS, Records, curve_rows, read_curves_csv
from lab.harness.experiment import Experiment, GoldenTolerance
from lab.resources import repository_root

METRIC_TRIAL = -1  # the "trial" of a golden row that holds a record's scalar metric
_ARRAY = "arrays/"  # the prefix of a golden row that holds an array entry: arrays/NAME/SHAPE


def golden_table(records: Records) -> str:
    """The golden rows of ``records`` (module docstring), in condition, seed order."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CURVE_COLUMNS)
    for condition in records.conditions:
        for record in records.of(condition):
            seed = record["seed"]
            writer.writerows(curve_rows(record))
            for metric, value in record.get("metrics", {}).items():
                writer.writerow([condition, seed, METRIC_TRIAL, metric, repr(math.nan if value is None else float(value))])
            for name in records.experiment.golden_arrays:
                array = np.asarray(record.get("arrays", {})[name], dtype=np.float64)
                shape = "x".join(map(str, array.shape))
                for index, value in enumerate(array.ravel().tolist()):
                    writer.writerow([condition, seed, index, f"{_ARRAY}{name}/{shape}", repr(value)])
    return buffer.getvalue()


def records_from_golden(experiment: Experiment, path: Path) -> Records:
    """The records a golden table holds: curves, metrics and the named arrays of each
    (condition, seed), as ``Records`` (without the arrays it does not name)."""
    rows: dict[tuple[str, int], dict[str, Any]] = {}
    arrays: dict[tuple[str, int, str], tuple[tuple[int, ...], dict[int, float]]] = {}
    for (condition, seed, trial, metric), value in read_curves_csv(path).items():
        record = rows.setdefault((condition, seed), {"condition": condition, "seed": seed, "status": "ok",
                                                     "scale": "quick",  # a golden file is the quick scale's
                                                     "curves": {}, "metrics": {}, "arrays": {}})
        if metric.startswith(_ARRAY):
            name, shape = metric[len(_ARRAY):].rsplit("/", 1)
            dims = tuple(int(d) for d in shape.split("x")) if shape else ()
            arrays.setdefault((condition, seed, name), (dims, {}))[1][trial] = value
        elif trial == METRIC_TRIAL:
            record["metrics"][metric] = value
        else:
            record["curves"].setdefault(metric, {})[trial] = value
    for record in rows.values():
        record["curves"] = {m: [by_trial[t] for t in sorted(by_trial)] for m, by_trial in record["curves"].items()}
    for (condition, seed, name), (dims, entries) in arrays.items():
        flat = [entries[i] for i in sorted(entries)]
        rows[(condition, seed)]["arrays"][name] = np.array(flat, dtype=np.float64).reshape(dims).tolist()
    return Records(experiment, sorted(rows.values(), key=lambda r: r["seed"]))


def golden_dir() -> Path:
    root = repository_root()
    if root is None:
        raise FileNotFoundError("golden curves live in the source checkout's tests/golden/; run from a clone")
    return root / "tests" / "golden"


def golden_path(name: str) -> Path:
    return golden_dir() / f"{name}.csv"


def compare(actual_csv: Path, golden_csv: Path, tolerance: GoldenTolerance) -> list[str]:
    """Human-readable mismatches between two curves files (empty list: they agree)."""
    actual, golden = read_curves_csv(actual_csv), read_curves_csv(golden_csv)
    problems = []
    for key in sorted(set(golden) | set(actual)):
        where = "condition={}, seed={}, trial={}, metric={}".format(*key)
        if key not in actual:
            problems.append(f"{where}: missing now (golden {golden[key]!r})")
        elif key not in golden:
            problems.append(f"{where}: new value {actual[key]!r} not in the golden file")
        else:
            g, a = golden[key], actual[key]
            if not (a == g or abs(a - g) <= tolerance.atol + tolerance.rtol * abs(g) or (a != a and g != g)):
                problems.append(
                    f"{where}: golden {g!r}, now {a!r} (moved by {a - g:+.3g}; "
                    f"tolerance atol={tolerance.atol:g} rtol={tolerance.rtol:g}: {tolerance.why})"
                )
    return problems


def run_quick(experiment: Experiment, out_dir: Path) -> Path:
    """Run the quick scale serially into ``out_dir`` and return the path of its golden table."""
    from lab.harness.aggregate import write_outputs
    from lab.harness.store import write_text_atomic
    from lab.harness.sweep import run_sweep

    scale = experiment.scale("quick")
    result = run_sweep(experiment, scale, out_dir, jobs=1, progress=False, force=True)
    if result.failed:
        first = result.failed[0]
        raise RuntimeError(f"{experiment.name}: {len(result.failed)} quick job(s) failed, e.g. "
                           f"{first['condition']} seed {first['seed']}: {first.get('error')}")
    write_outputs(experiment, scale, result.records, out_dir, wall_time_s=result.wall_time_s)
    table = Path(out_dir) / experiment.name / "golden.csv"
    write_text_atomic(table, golden_table(Records(experiment, result.records)))
    return table


def update(experiment: Experiment) -> Path:
    """Recompute the quick records and write their golden table as the new golden file."""
    target = golden_path(experiment.name)
    with tempfile.TemporaryDirectory() as tmp:
        curves = run_quick(experiment, Path(tmp))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(curves, target)
    return target


EXACT = GoldenTolerance(0.0, 0.0, "exact: a change meant to move no number moves none, to the last bit")


def check(experiment: Experiment, *, exact: bool = False) -> list[str]:
    """Recompute the quick records and compare their golden table with the golden file, within the
    experiment's tolerance or, with ``exact``, bit for bit (how a neutral change is shown to be
    one before ``lab verify --restamp``)."""
    target = golden_path(experiment.name)
    if not target.is_file():
        return [f"no golden file {target}; create it with `lab golden update {experiment.name}`"]
    with tempfile.TemporaryDirectory() as tmp:
        return compare(run_quick(experiment, Path(tmp)), target, EXACT if exact else experiment.golden)
