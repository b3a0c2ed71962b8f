"""RFWR benchmarks: how fast one incremental update is with the compiled engine (the default,
``lab.learners.rfwr.compiled``), the NumPy engine vectorised over the active fields (the
default before it) and the straightforward per-field NumPy loop (``lab.learners.rfwr.reference``,
the oracle), on 2-D and 4-D inputs."""

from __future__ import annotations

import copy

import numpy as np

from lab.harness.bench import benchmark, headline_entry, repeats_for, side_by_side
from lab.learners.rfwr import RFWR

_UNIT_STD = 1.0 / np.sqrt(3.0)  # standard deviation of U[-1, 1]: the inputs' norm_in


def _cross(X: np.ndarray) -> np.ndarray:
    x1, x2 = X[:, 0], X[:, 1]
    return np.maximum.reduce([np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))])


def _target(X: np.ndarray) -> np.ndarray:
    """The cross function in the first two inputs, plus a smooth interaction of the others."""
    y = _cross(X)
    if X.shape[1] >= 4:
        y = y + 0.5 * np.sin(2.0 * X[:, 2]) * X[:, 3]
    return y


def _trained_model(n_in: int, n_train: int, n_timed: int) -> tuple[RFWR, np.ndarray, np.ndarray]:
    """A model trained on ``n_train`` noisy samples (so its field count is the one a learning
    run works with) and a fresh stream of ``n_timed`` samples to time updates on."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1.0, 1.0, (n_train + n_timed, n_in))
    Y = _target(X) + 0.1 * rng.standard_normal(len(X))
    model = RFWR(n_in, norm_in=_UNIT_STD)
    model.update_batch(X[:n_train], Y[:n_train])
    return model, X[n_train:], Y[n_train:]


def _mean_active_fields(model: RFWR, X: np.ndarray) -> float:
    """Average number of fields with w > 0.001, i.e. updated, per sample of ``X``."""
    c = model.centers_
    D = model.metrics_
    d = X[:, None, :] - c[None]
    q = np.einsum("pki,kij,pkj->pk", d, D, d)
    return float(np.mean(np.sum(np.exp(-0.5 * q) > 1e-3, axis=1)))


@benchmark("rfwr-update", "RFWR updates/s, 2-D and 4-D inputs: compiled engine vs NumPy vectorised over active fields "
                         "vs per-field NumPy loop")
def rfwr_update(quick: bool) -> dict:
    n_train = 2000 if quick else 20000
    n_timed = {2: 200, 4: 30} if quick else {2: 2000, 4: 100}
    results: dict = {}
    headline: dict = {}
    engines = {"compiled": "compiled", "vectorized": "vectorized", "per_field_loop": "reference"}
    for n_in in (2, 4):
        base, X, Y = _trained_model(n_in, n_train, n_timed[n_in])

        def run(engine: str, base=base, X=X, Y=Y):
            def go():
                model = copy.deepcopy(base)  # every repeat starts from the same trained state
                model.engine = engine
                model.update_batch(X, Y)
            return go

        timing = side_by_side({name: run(engine) for name, engine in engines.items()},
                              repeats=repeats_for(quick, full=5, quick_repeats=2))
        timing["updates_per_s"] = {k: len(X) / v for k, v in timing["median_s"].items()}
        times = timing["times_s"]
        rounds = range(len(times["compiled"]))
        timing["n_fields"] = base.n_fields
        timing["mean_active_fields"] = _mean_active_fields(base, X)
        timing["n_train"] = n_train
        timing["n_timed_updates"] = len(X)
        results[f"{n_in}d"] = timing
        headline[f"rfwr_updates_per_s[{n_in}d]"] = headline_entry(
            [len(X) / t for t in times["compiled"]], target=None, unit="updates/s",
            note=f"compiled engine, {base.n_fields} fields, {timing['mean_active_fields']:.1f} active per sample")
        for name, target in (("per_field_loop", None), ("vectorized", None)):
            headline[f"rfwr_speedup_{name}[{n_in}d]"] = headline_entry(
                [times[name][r] / times["compiled"][r] for r in rounds], target=target, unit="ratio",
                note=f"time of the {name.replace('_', ' ')} engine over the compiled one, same samples and state")
    results["headline"] = headline
    return results
