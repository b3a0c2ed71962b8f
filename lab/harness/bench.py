"""Benchmarks: registered functions returning named measurements, written to
``DIR/bench/metrics.json`` and ``DIR/bench/REPORT.md``.

Speed is measured as ratios taken side by side in one process: ``side_by_side`` runs the
candidates interleaved (A, B, A, B ...), so machine load drifts affect both alike, and
reports each candidate's median, min and max time and, round by round, its ratio to the
first candidate (median, min and max of those per-round ratios). Absolute times are for
context only. Benchmarks live in ``benchmarks/*.py`` and register with ``@benchmark``.

Conventions a benchmark keeps (the benchmark decides its sizes; the harness checks them):

- **Repeats.** Outside quick mode every side-by-side timing takes at least ``MIN_REPEATS``
  (5) interleaved rounds: ``repeats_for(quick)`` gives the count, and ``side_by_side``
  refuses fewer while ``run_benchmarks`` runs in full mode. Quick mode (tests, first looks)
  may take a single round: its numbers show that the benchmark works, not how fast anything is.
- **Headline.** The returned dict may hold ``"headline"``: ``{metric: {"value", "min",
  "max", "target", "unit", "note"}}`` with ``value`` the median, ``min``/``max`` its spread
  over the rounds (finite numbers, ``min <= value <= max``), ``target`` a string such as
  ``"<= 1.5"`` (operator ``<=``, ``>=``, ``<`` or ``>`` and a number) or None, and ``unit``
  and ``note`` strings. ``run_benchmarks`` validates every entry (a malformed one is an error
  naming the benchmark and the field), adds ``meets_target`` and collects all of them in the
  top-level ``"headline"`` table of metrics.json, REPORT.md and README's Performance section.

A benchmark that raises is recorded with its error and the others still run.
"""

from __future__ import annotations

import importlib.util
import math
import platform
import re
import shlex
import statistics
import sys
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from lab.atomic_io import write_text_atomic
from lab.harness.aggregate import environment_info
from lab.harness.blas import one_blas_thread
from lab.harness.readme import replace_marked_block
from lab.harness.store import write_json_atomic
from lab.resources import resource_dir

MIN_REPEATS = 5
"""Interleaved rounds every side-by-side timing takes outside quick mode."""

README_START = "<!-- bench:start -->"
README_END = "<!-- bench:end -->"

HEADLINE_FIELDS = ("value", "min", "max", "target", "unit", "note")
_TARGET = re.compile(r"^\s*(<=|>=|<|>)\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*$")
_OPERATORS: dict[str, Callable[[float, float], bool]] = {
    "<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b, "<": lambda a, b: a < b, ">": lambda a, b: a > b,
}


@dataclass(frozen=True)
class Benchmark:
    name: str
    description: str
    run: Callable[[bool], dict[str, Any]]  # quick -> measurements


_BENCHMARKS: dict[str, Benchmark] = {}
_FULL_RUN = False  # True while run_benchmarks runs in full mode: side_by_side then checks repeats


def benchmark(name: str, description: str) -> Callable[[Callable], Callable]:
    """Register ``fn(quick: bool) -> {measurement: value}`` as benchmark ``name``."""

    def wrap(fn: Callable) -> Callable:
        existing = _BENCHMARKS.get(name)
        if existing is not None and existing.run.__code__.co_filename != fn.__code__.co_filename:
            raise ValueError(f"benchmark {name!r} registered twice")
        _BENCHMARKS[name] = Benchmark(name, description, fn)
        return fn

    return wrap


def repeats_for(quick: bool, full: int = MIN_REPEATS, quick_repeats: int = 1) -> int:
    """The number of interleaved rounds: ``quick_repeats`` in quick mode, else ``full``
    (which must be at least ``MIN_REPEATS``)."""
    if not quick and full < MIN_REPEATS:
        raise ValueError(f"full-mode benchmarks take at least {MIN_REPEATS} repeats, got {full}")
    return quick_repeats if quick else full


def _spread(values: Sequence[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def side_by_side(candidates: Mapping[str, Callable[[], Any]], *, repeats: int, warmup: int = 1,
                 self_timed: bool = False) -> dict[str, Any]:
    """Time each candidate ``repeats`` times, interleaved (one round runs every candidate once).
    With ``self_timed`` each call returns the seconds it measured itself (so untimed set-up, a
    reset or a copy, stays out, and a candidate run elsewhere, e.g. in a subprocess, can report
    its own time) and those are the times.

    Returns per candidate ``median_s``, ``min_s`` and ``max_s`` (seconds), ``ratio_to_<first>``
    (median over the first's median), ``round_ratio_to_<first>`` (``{"median", "min",
    "max"}`` of the ratios taken within each round) and ``times_s`` (every round's time).
    Outside quick mode (``run_benchmarks(quick=False)``) ``repeats`` must be at least
    ``MIN_REPEATS``.
    """
    if repeats < 1:
        raise ValueError("repeats must be >= 1")
    if _FULL_RUN and repeats < MIN_REPEATS:
        raise ValueError(f"a full-mode benchmark takes at least {MIN_REPEATS} interleaved repeats, got {repeats} "
                         "(use lab.harness.bench.repeats_for(quick))")
    names = list(candidates)
    if not names:
        raise ValueError("side_by_side needs at least one candidate")
    for _ in range(warmup):
        for fn in candidates.values():
            fn()
    times: dict[str, list[float]] = {n: [] for n in names}
    for _ in range(repeats):
        for name in names:
            start = time.perf_counter()
            measured = candidates[name]()
            elapsed = time.perf_counter() - start
            if self_timed:
                if not _finite(measured) or measured <= 0:
                    raise ValueError(f"self-timed candidate {name!r} returned {measured!r}, not a time in seconds")
                elapsed = float(measured)
            times[name].append(elapsed)
    first = names[0]
    medians = {n: statistics.median(t) for n, t in times.items()}
    round_ratios = {n: _spread([a / b for a, b in zip(times[n], times[first])]) for n in names}
    return {
        "median_s": medians,
        "min_s": {n: min(t) for n, t in times.items()},
        "max_s": {n: max(t) for n, t in times.items()},
        "ratio_to_" + first: {n: medians[n] / medians[first] for n in names},
        "round_ratio_to_" + first: round_ratios,
        "times_s": times,
        "repeats": repeats,
    }


# ---------------------------------------------------------------------------- headline
def parse_target(target: str) -> tuple[str, float]:
    """``"<= 1.5"`` -> ``("<=", 1.5)``; a ValueError for anything else."""
    match = _TARGET.match(target) if isinstance(target, str) else None
    if match is None:
        raise ValueError(f"target must be an operator (<=, >=, <, >) and a number, e.g. '<= 1.5', got {target!r}")
    return match.group(1), float(match.group(2))


def meets_target(value: float, target: str | None) -> bool | None:
    """Whether ``value`` meets ``target`` (``"<= 1.5"`` ...); None without a target."""
    if target is None:
        return None
    op, bound = parse_target(target)
    return bool(_OPERATORS[op](float(value), bound))


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def validate_headline(benchmark_name: str, headline: Any) -> dict[str, dict[str, Any]]:
    """Check a benchmark's ``headline`` block and return it with ``meets_target`` and
    ``benchmark`` added to each entry; a ValueError naming the benchmark, metric and field."""
    where = f"benchmark {benchmark_name!r}: headline"
    if not isinstance(headline, Mapping):
        raise ValueError(f"{where} must be a dict {{metric: entry}}, got {type(headline).__name__}")
    checked: dict[str, dict[str, Any]] = {}
    for metric, entry in headline.items():
        at = f"{where} {metric!r}"
        # An identifier, optionally qualified by what it was measured on: env_step_ratio_raw[lab/CartPole-v0],
        # render_ratio_raw[lab/CartPole-v0:camera=side].
        if not isinstance(metric, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\[[A-Za-z0-9_./:=-]+\])?", metric):
            raise ValueError(f"{where}: metric names are identifiers (letters, digits, _), optionally with a "
                             f"[qualifier], got {metric!r}")
        if not isinstance(entry, Mapping):
            raise ValueError(f"{at} must be a dict with fields {list(HEADLINE_FIELDS)}, got {type(entry).__name__}")
        missing = [f for f in HEADLINE_FIELDS if f not in entry]
        unknown = sorted(set(entry) - set(HEADLINE_FIELDS))
        if missing:
            raise ValueError(f"{at}: missing field(s) {missing} (needs {list(HEADLINE_FIELDS)})")
        if unknown:
            raise ValueError(f"{at}: unknown field(s) {unknown} (allowed {list(HEADLINE_FIELDS)})")
        for field_name in ("value", "min", "max"):
            if not _finite(entry[field_name]):
                raise ValueError(f"{at}: field {field_name!r} must be a finite number, got {entry[field_name]!r}")
        value, low, high = (float(entry[f]) for f in ("value", "min", "max"))
        tol = 1e-12 * max(1.0, abs(value))
        if not (low - tol <= value <= high + tol):
            raise ValueError(f"{at}: fields 'min' <= 'value' <= 'max' do not hold ({low!r}, {value!r}, {high!r})")
        if entry["target"] is not None:
            try:
                parse_target(entry["target"])
            except ValueError as exc:
                raise ValueError(f"{at}: field 'target': {exc}") from None
        for field_name in ("unit", "note"):
            if not isinstance(entry[field_name], str):
                raise ValueError(f"{at}: field {field_name!r} must be a string, got {entry[field_name]!r}")
        checked[metric] = {"value": value, "min": low, "max": high, "target": entry["target"],
                           "meets_target": meets_target(value, entry["target"]), "unit": entry["unit"],
                           "note": entry["note"], "benchmark": benchmark_name}
    return checked


def headline_entry(values: Sequence[float], *, target: str | None, unit: str, note: str,
                   value: float | None = None) -> dict[str, Any]:
    """A headline entry from per-round values: their median (or ``value``), min and max."""
    values = [float(v) for v in values]
    if not values:
        raise ValueError("headline_entry needs at least one value")
    return {"value": statistics.median(values) if value is None else float(value), "min": min(values),
            "max": max(values), "target": target, "unit": unit, "note": note}


# ---------------------------------------------------------------------------- running
def _load_all() -> None:
    for path in sorted(resource_dir("benchmarks").glob("*.py")):
        if path.name.startswith("_"):
            continue
        module_name = f"lab_benchmarks.{path.stem}"
        if module_name in sys.modules:
            continue
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        spec.loader.exec_module(module)


def list_benchmarks() -> list[Benchmark]:
    _load_all()
    return [_BENCHMARKS[k] for k in sorted(_BENCHMARKS)]


def bench_command(*, quick: bool, names: Sequence[str] | None, out_dir: Path) -> str:
    """The ``lab bench`` command line that regenerates these results."""
    parts = ["lab", "bench"] + (["--quick"] if quick else []) + list(names or [])
    if Path(out_dir) != Path("results"):
        parts += ["--out", str(out_dir)]
    return " ".join(shlex.quote(p) for p in parts)


def _peer_versions() -> dict[str, str]:
    """Versions of the packages the benchmarks compare against or run on."""
    from importlib import metadata

    versions = {}
    for dist in ("nfoursid", "distributed", "numba", "pandas"):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = "not installed"
    return versions


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def run_benchmarks(out_dir: Path, *, quick: bool, names: list[str] | None = None) -> dict[str, Any]:
    """Run the benchmarks (all, or ``names``) and write ``out_dir/bench/metrics.json`` and
    ``out_dir/bench/REPORT.md``; returns the metrics (``"failed"`` lists benchmarks that raised)."""
    global _FULL_RUN
    available = {b.name: b for b in list_benchmarks()}
    unknown = sorted(set(names or []) - set(available))
    if unknown:
        raise KeyError(f"unknown benchmarks {unknown}; known: {sorted(available)}")
    results: dict[str, Any] = {}
    headline: dict[str, dict[str, Any]] = {}
    failed: list[str] = []
    started_at = datetime.now(timezone.utc).isoformat(timespec="seconds")
    for name in names or sorted(available):
        started = time.perf_counter()
        entry: dict[str, Any] = {"description": available[name].description}
        previous, _FULL_RUN = _FULL_RUN, not quick
        try:
            with one_blas_thread():  # as every job runs: the peers and the lab are timed alike
                measurements = dict(available[name].run(quick))
            checked = validate_headline(name, measurements.pop("headline", {}))
            clash = sorted(set(checked) & set(headline))
            if clash:
                raise ValueError(f"benchmark {name!r}: headline metric(s) {clash} already reported by "
                                 f"{sorted({headline[m]['benchmark'] for m in clash})}")
            headline.update(checked)
            entry.update(measurements=measurements, headline=sorted(checked))
        except Exception as exc:
            failed.append(name)
            entry.update(error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
        finally:
            _FULL_RUN = previous
        entry["wall_time_s"] = time.perf_counter() - started
        results[name] = entry
    metrics = {
        "quick": quick,
        "command": bench_command(quick=quick, names=names, out_dir=out_dir),
        "started": started_at,
        "headline": headline,
        "failed": failed,
        "benchmarks": results,
        **environment_info(),
    }
    metrics["machine"]["cpu_model"] = _cpu_model()
    metrics["versions"].update(_peer_versions())
    bench_dir = Path(out_dir) / "bench"
    write_json_atomic(bench_dir / "metrics.json", metrics, strict=True)
    write_text_atomic(bench_dir / "REPORT.md", render_report(metrics))
    return metrics


# ---------------------------------------------------------------------------- rendering
def _num(x: float) -> str:
    if x == 0 or 1e-3 <= abs(x) < 1e5:
        return f"{x:.4g}" if abs(x) < 1000 else f"{x:.0f}"
    return f"{x:.3e}"


def headline_table(headline: Mapping[str, Mapping[str, Any]]) -> str:
    """The headline entries as a markdown table: metric, value, [min, max], target, meets."""
    lines = ["| metric | value | [min, max] | target | meets | note |", "|---|---|---|---|---|---|"]
    for metric, e in headline.items():
        unit = f" {e['unit']}" if e.get("unit") else ""
        meets = {True: "yes", False: "**no**", None: "-"}[e.get("meets_target")]
        note = str(e.get("note", "")).replace("|", "\\|").replace("\n", " ")
        lines.append(f"| `{metric}` | {_num(e['value'])}{unit} | [{_num(e['min'])}, {_num(e['max'])}] "
                     f"| {e.get('target') or '-'} | {meets} | {note} |")
    return "\n".join(lines)


def _machine_line(metrics: Mapping[str, Any]) -> str:
    m, v = metrics.get("machine", {}), metrics.get("versions", {})
    versions = ", ".join(f"{k} {val}" for k, val in v.items())
    return f"{m.get('cpu_model') or m.get('processor') or m.get('machine', '?')}, {m.get('cpus', '?')} CPUs, {m.get('platform', '')}; {versions}"


def render_report(metrics: Mapping[str, Any]) -> str:
    """``bench/REPORT.md``: the headline table, failures, machine and versions, the command."""
    scale = "quick (sizes too small to read as speed; they show the benchmarks work)" if metrics["quick"] else "full"
    lines = [
        "# lab bench", "",
        f"Regenerate with `{metrics['command']}` (started {metrics.get('started', '?')}, scale: {scale}).",
        "Every timing is interleaved side by side in one run; value is the median over the rounds, "
        "[min, max] the spread.", "",
        headline_table(metrics["headline"]) if metrics["headline"] else "No headline metrics.", "",
    ]
    if metrics.get("failed"):
        lines += ["Failed benchmarks:", ""]
        lines += [f"- `{n}`: {metrics['benchmarks'][n]['error']}" for n in metrics["failed"]] + [""]
    lines += ["Benchmarks run:", ""]
    lines += [f"- `{n}` ({b['wall_time_s']:.1f} s): {b['description']}" for n, b in metrics["benchmarks"].items()]
    lines += ["", f"Machine: {_machine_line(metrics)}.", ""]
    return "\n".join(lines)


def render_readme_section(metrics: Mapping[str, Any]) -> str:
    """README's Performance block (between the markers), from bench metrics."""
    lines = [README_START,
             "<!-- generated by `lab bench --readme` from the bench/metrics.json of the run named below; edits here are overwritten -->", ""]
    if metrics.get("quick"):
        lines += ["*Generated from a quick run: the sizes are too small for these numbers to mean speed.*", ""]
    lines += [headline_table(metrics["headline"]) if metrics["headline"] else "No headline metrics recorded.", ""]
    if metrics.get("failed"):
        lines += [f"Failed in that run: {', '.join(f'`{n}`' for n in metrics['failed'])}.", ""]
    lines += [f"Measured by `{metrics['command']}` ({metrics.get('started', '?')}) on {_machine_line(metrics)}. "
              "Regenerate with `make bench` (`lab bench`, then `lab bench --readme`).", README_END]
    return "\n".join(lines)


def replace_readme_section(text: str, section: str) -> str:
    """``text`` with the block from ``README_START`` to ``README_END`` (markers included)
    replaced by ``section``; everything outside it unchanged."""
    return replace_marked_block(text, README_START, README_END, section)


def update_readme(readme: Path, metrics_path: Path) -> None:
    """Rewrite README's Performance block from a bench ``metrics.json``."""
    import json

    metrics = json.loads(Path(metrics_path).read_text())
    readme = Path(readme)
    write_text_atomic(readme, replace_readme_section(readme.read_text(), render_readme_section(metrics)))
