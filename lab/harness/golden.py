"""Golden-curve regression tests.

The quick scale of each experiment, with its fixed seeds, produces ``curves.csv``; a copy is
committed as ``tests/golden/<name>.csv``. ``compare`` lists every (condition, seed, trial,
metric) that moved beyond the experiment's ``GoldenTolerance``, or appeared, or vanished.
``lab golden update NAME`` rewrites the file deliberately (review the diff before committing).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from lab.harness.aggregate import read_curves_csv
from lab.harness.experiment import Experiment, GoldenTolerance
from lab.resources import repository_root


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
            if not (abs(a - g) <= tolerance.atol + tolerance.rtol * abs(g) or (a != a and g != g)):
                problems.append(
                    f"{where}: golden {g!r}, now {a!r} (moved by {a - g:+.3g}; "
                    f"tolerance atol={tolerance.atol:g} rtol={tolerance.rtol:g}: {tolerance.why})"
                )
    return problems


def run_quick(experiment: Experiment, out_dir: Path) -> Path:
    """Run the quick scale serially into ``out_dir`` and return its curves.csv."""
    from lab.harness.aggregate import write_outputs
    from lab.harness.sweep import run_sweep

    scale = experiment.scale("quick")
    result = run_sweep(experiment, scale, out_dir, jobs=1, progress=False, force=True)
    if result.failed:
        first = result.failed[0]
        raise RuntimeError(f"{experiment.name}: {len(result.failed)} quick job(s) failed, e.g. "
                           f"{first['condition']} seed {first['seed']}: {first.get('error')}")
    write_outputs(experiment, scale, result.records, out_dir, wall_time_s=result.wall_time_s)
    return Path(out_dir) / experiment.name / "curves.csv"


def update(experiment: Experiment) -> Path:
    """Recompute the quick curves and write them as the new golden file."""
    target = golden_path(experiment.name)
    with tempfile.TemporaryDirectory() as tmp:
        curves = run_quick(experiment, Path(tmp))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(curves, target)
    return target


EXACT = GoldenTolerance(0.0, 0.0, "exact: a change meant to move no number moves none, to the last bit")


def check(experiment: Experiment, *, exact: bool = False) -> list[str]:
    """Recompute the quick curves and compare them with the golden file, within the
    experiment's tolerance or, with ``exact``, bit for bit (how a neutral change is shown to be
    one before ``lab verify --restamp``)."""
    target = golden_path(experiment.name)
    if not target.is_file():
        return [f"no golden file {target}; create it with `lab golden update {experiment.name}`"]
    with tempfile.TemporaryDirectory() as tmp:
        return compare(run_quick(experiment, Path(tmp)), target, EXACT if exact else experiment.golden)
