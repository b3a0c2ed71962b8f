"""Benchmarks: registered functions returning named measurements, written to
``DIR/bench/metrics.json``.

Speed is measured as ratios taken side by side in one process (A, B, A, B ..., median of
each), so machine load drifts affect both candidates alike; absolute times are reported for
context only. Benchmarks live in ``benchmarks/*.py`` and register with ``@benchmark``.
"""

from __future__ import annotations

import importlib.util
import statistics
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lab.harness.aggregate import environment_info
from lab.harness.store import write_json_atomic
from lab.resources import resource_dir


@dataclass(frozen=True)
class Benchmark:
    name: str
    description: str
    run: Callable[[bool], dict[str, Any]]  # quick -> measurements


_BENCHMARKS: dict[str, Benchmark] = {}


def benchmark(name: str, description: str) -> Callable[[Callable], Callable]:
    """Register ``fn(quick: bool) -> {measurement: value}`` as benchmark ``name``."""

    def wrap(fn: Callable) -> Callable:
        existing = _BENCHMARKS.get(name)
        if existing is not None and existing.run.__code__.co_filename != fn.__code__.co_filename:
            raise ValueError(f"benchmark {name!r} registered twice")
        _BENCHMARKS[name] = Benchmark(name, description, fn)
        return fn

    return wrap


def side_by_side(candidates: Mapping[str, Callable[[], Any]], *, repeats: int, warmup: int = 1) -> dict[str, Any]:
    """Time each candidate ``repeats`` times, interleaved; medians in seconds and the ratio of
    each candidate's median to the first one's."""
    if repeats < 1:
        raise ValueError("repeats must be >= 1")
    names = list(candidates)
    for _ in range(warmup):
        for fn in candidates.values():
            fn()
    times: dict[str, list[float]] = {n: [] for n in names}
    for _ in range(repeats):
        for name in names:
            start = time.perf_counter()
            candidates[name]()
            times[name].append(time.perf_counter() - start)
    medians = {n: statistics.median(t) for n, t in times.items()}
    return {
        "median_s": medians,
        "ratio_to_" + names[0]: {n: medians[n] / medians[names[0]] for n in names},
        "repeats": repeats,
    }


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


def run_benchmarks(out_dir: Path, *, quick: bool, names: list[str] | None = None) -> dict[str, Any]:
    available = {b.name: b for b in list_benchmarks()}
    unknown = sorted(set(names or []) - set(available))
    if unknown:
        raise KeyError(f"unknown benchmarks {unknown}; known: {sorted(available)}")
    results: dict[str, Any] = {}
    for name in names or sorted(available):
        started = time.perf_counter()
        measurements = available[name].run(quick)
        results[name] = {
            "description": available[name].description,
            "measurements": measurements,
            "wall_time_s": time.perf_counter() - started,
        }
    metrics = {"quick": quick, "benchmarks": results, **environment_info()}
    write_json_atomic(Path(out_dir) / "bench" / "metrics.json", metrics, strict=True)
    return metrics
