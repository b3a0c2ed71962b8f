"""Policy-learner benchmarks: our N4SID beside the ``nfoursid`` package on the same data, and
how HSE-PSR's fit time grows with the training set."""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import linear_sum_assignment

from lab.data import Trajectory
from lab.harness.bench import benchmark, side_by_side
from lab.learners.policy_id.hsepsr import HSEPSRPolicy
from lab.learners.policy_id.n4sid import N4SIDPolicy
from lab.learners.policy_id.subspace import markov_parameters


def _system(rng: np.random.Generator):
    """A 3rd-order, 2-input 2-output innovation-form system with known eigenvalues."""
    eig = np.array([0.9 * np.exp(0.6j), 0.9 * np.exp(-0.6j), -0.7])
    J = np.array([[eig[0].real, eig[0].imag, 0.0], [-eig[0].imag, eig[0].real, 0.0], [0.0, 0.0, -0.7]])
    T = rng.standard_normal((3, 3))
    A = T @ J @ np.linalg.inv(T)
    return (A, rng.standard_normal((3, 2)), rng.standard_normal((2, 3)), rng.standard_normal((2, 2)),
            0.3 * rng.standard_normal((3, 2))), eig


def _simulate(system, N: int, rng: np.random.Generator):
    A, B, C, D, K = system
    u = rng.standard_normal((N, 2))
    e = 0.3 * rng.standard_normal((N, 2))
    x, y = np.zeros(3), np.zeros((N, 2))
    for t in range(N):
        y[t] = C @ x + D @ u[t] + e[t]
        x = A @ x + B @ u[t] + K @ e[t]
    return u, y


def _eig_error(true, est) -> float:
    rows, cols = linear_sum_assignment(np.abs(true[:, None] - est[None, :]))
    return float(np.max(np.abs(true[rows] - est[cols]) / np.abs(true[rows])))


@benchmark("n4sid-vs-nfoursid", "N4SID fit time and accuracy beside the nfoursid package, same data and horizon")
def n4sid_vs_nfoursid(quick: bool) -> dict:
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    rng = np.random.default_rng(0)
    system, eig = _system(rng)
    truth = markov_parameters(*system[:4], 20)
    out: dict = {}
    for N in ((1000, 2000) if quick else (2000, 4000)):  # nfoursid keeps an N x N SVD factor
        u, y = _simulate(system, N, rng)
        frame = pd.DataFrame(np.hstack([u, y]), columns=["u0", "u1", "y0", "y1"])
        trajectory = Trajectory(t=np.arange(N) * 0.01, observations=u, actions=y)
        fitted = {}

        def ours():
            fitted["ours"] = N4SIDPolicy(order=3, horizon=10, method="n4sid").fit(trajectory)

        def theirs():
            peer = NFourSID(frame, output_columns=["y0", "y1"], input_columns=["u0", "u1"], num_block_rows=10)
            peer.subspace_identification()
            fitted["nfoursid"] = peer.system_identification(rank=3)[0]

        timing = side_by_side({"ours": ours, "nfoursid": theirs}, repeats=2 if quick else 5)
        model = fitted["nfoursid"]
        theirs_markov = markov_parameters(model.a, model.b, model.c, model.d, 20)
        ours_markov = fitted["ours"].markov_parameters(20)
        rel = lambda a, b: float(np.linalg.norm(a - b) / np.linalg.norm(b))  # noqa: E731
        out[f"N={N}"] = {
            **timing,
            "eigenvalue_error": {"ours": _eig_error(eig, fitted["ours"].eigenvalues_),
                                 "nfoursid": _eig_error(eig, np.linalg.eigvals(model.a))},
            "markov_error": {"ours": rel(ours_markov, truth), "nfoursid": rel(theirs_markov, truth)},
            "ours_vs_nfoursid_markov": rel(ours_markov, theirs_markov),
        }
    # Ours alone at a size nfoursid cannot hold in memory.
    N = 20_000 if not quick else 10_000
    u, y = _simulate(system, N, rng)
    start = time.perf_counter()
    big = N4SIDPolicy(order=3, horizon=10, method="n4sid").fit(Trajectory(t=np.arange(N) * 0.01, observations=u, actions=y))
    out[f"ours_only_N={N}"] = {"fit_s": time.perf_counter() - start,
                               "eigenvalue_error": _eig_error(eig, big.eigenvalues_)}
    return out


def _hysteresis(T: int, seed: int) -> Trajectory:
    """The stateful nonlinear policy of tests/test_hsepsr.py."""
    rng = np.random.default_rng(seed)
    o, a = np.zeros((T, 1)), np.zeros((T, 1))
    x, mode = 0.0, 1.0
    for t in range(T):
        o[t, 0] = x
        mode = 1.0 if x > 1.0 else (-1.0 if x < -1.0 else mode)
        a[t, 0] = mode + 0.8 * np.sin(2 * x) + rng.standard_normal()
        x = 0.95 * x + np.sqrt(1 - 0.95**2) * rng.standard_normal()
    return Trajectory(t=np.arange(T) * 0.1, observations=o, actions=a)


@benchmark("hsepsr-scaling", "HSE-PSR fit time as the training set doubles (expected about linear)")
def hsepsr_scaling(quick: bool) -> dict:
    sizes = (500, 1000, 2000) if quick else (1250, 2500, 5000, 10000, 20000)
    data = {n: _hysteresis(n, 0) for n in sizes}
    timing = side_by_side({f"N={n}": (lambda n=n: HSEPSRPolicy().fit(data[n])) for n in sizes},
                          repeats=2 if quick else 3, warmup=0 if quick else 1)
    medians = [timing["median_s"][f"N={n}"] for n in sizes]
    timing["per_doubling"] = {f"{a}->{b}": m2 / m1 for a, b, m1, m2 in zip(sizes, sizes[1:], medians, medians[1:])}
    timing["seconds_per_1000_samples"] = {f"N={n}": 1000 * m / n for n, m in zip(sizes, medians)}
    return timing
