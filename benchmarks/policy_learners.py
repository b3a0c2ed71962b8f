"""Policy-learner benchmarks: our N4SID beside the ``nfoursid`` package on the same data, and
how HSE-PSR's fit time grows with the training set."""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import linear_sum_assignment

from lab.data import Trajectory
from lab.harness.bench import benchmark, headline_entry, repeats_for, side_by_side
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


def _steady_state_gain(A, C, Q, R, S) -> np.ndarray:
    """The predictor-form steady-state Kalman gain of ``x' = A x + w``, ``y = C x + v`` with
    ``E[w w'] = Q``, ``E[v v'] = R``, ``E[w v'] = S`` (the filter DARE). Not the lab's
    ``subspace.kalman_predictor_gain`` on purpose: the bench turns both fits (ours and
    nfoursid's) into predictors with one bare DARE, free of the lab's regularisation and
    fallback, so that the judge of the comparison is neither side's code."""
    from scipy.linalg import solve_discrete_are

    P = solve_discrete_are(A.T, C.T, Q, R, s=S)
    return (A @ P @ C.T + S) @ np.linalg.inv(C @ P @ C.T + R)


def _one_step_errors(A, B, C, D, K, u, y) -> np.ndarray:
    """Errors ``y_t - (C z_t + D u_t)`` of the innovation-form predictor
    ``z' = A z + B u + K (y - C z - D u)`` from ``z = 0``: the one predictor both fits run."""
    z, errors = np.zeros(A.shape[0]), np.empty_like(y)
    for t in range(len(y)):
        errors[t] = y[t] - C @ z - D @ u[t]
        z = A @ z + B @ u[t] + K @ errors[t]
    return errors


def _rms(errors: np.ndarray, burn_in: int) -> float:
    return float(np.sqrt(np.mean(errors[burn_in:] ** 2)))


ORDER, HORIZON, BURN_IN = 3, 10, 50


@benchmark("n4sid-vs-nfoursid", "N4SID fit time and one-step prediction error beside the nfoursid package: "
                               "same data, split, order and horizon, both as steady-state Kalman predictors")
def n4sid_vs_nfoursid(quick: bool) -> dict:
    """Each round draws a fresh data set from the same 3rd-order system (N samples to train,
    N to test), fits both on the training half centred by its means (timed, in alternating
    order; ours centres it itself, nfoursid, which assumes zero-mean data, is given it centred),
    and runs both
    models as innovation-form predictors over the test half: ours with its own Kalman gain
    ``K_``, nfoursid's with the steady-state gain of its noise covariance (its ``Kalman``
    class is the time-varying filter from P = I, whose limit that gain is). Ours is run with
    the lab's defaults (CVA weighting, prediction-error refinement) for the headline, and for
    comparison with N4SID's unit weighting (the one nfoursid's unweighted SVD matches) and
    without the refinement (the subspace estimate alone)."""
    system, eig = _system(np.random.default_rng(0))
    N = 600 if quick else 4000  # nfoursid's SVD keeps an N x N factor: it cannot go far beyond this
    rounds = repeats_for(quick)
    # Round 0 warms up (imports, BLAS, caches) and is not kept.
    rows = [_n4sid_round(system, eig, N, r) for r in range(rounds + 1)][1:]
    return _n4sid_summary(rows, N, rounds)


def _n4sid_round(system, eig, N: int, r: int) -> dict:
    """Round ``r`` of ``n4sid_vs_nfoursid``: a fresh data set, every fit (the default pair timed,
    in alternating order) and their held-out errors."""
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    truth = markov_parameters(*system[:4], 20)
    rel = lambda a, b: float(np.linalg.norm(a - b) / np.linalg.norm(b))  # noqa: E731
    u, y = _simulate(system, 2 * N, np.random.default_rng(1000 + r))
    (u_fit, y_fit), (u_test, y_test) = (u[:N], y[:N]), (u[N:], y[N:])
    train = Trajectory(t=np.arange(N) * 0.01, observations=u_fit, actions=y_fit)
    # nfoursid assumes zero-mean data; ours centres its own. Both see the same data: the
    # training half centred by its means (the test half centred the same way below).
    u_mean, y_mean = u_fit.mean(axis=0), y_fit.mean(axis=0)
    frame = pd.DataFrame(np.hstack([u_fit - u_mean, y_fit - y_mean]), columns=["u0", "u1", "y0", "y1"])
    raw_frame = pd.DataFrame(np.hstack([u_fit, y_fit]), columns=["u0", "u1", "y0", "y1"])
    fitted, seconds = {}, {}

    def ours(weighting="cva", refine=True):
        fitted["ours"] = N4SIDPolicy(order=ORDER, horizon=HORIZON, method="n4sid", weighting=weighting,
                                     refine=refine).fit(train)

    def theirs(data=frame, key="nfoursid"):
        peer = NFourSID(data, output_columns=["y0", "y1"], input_columns=["u0", "u1"], num_block_rows=HORIZON)
        peer.subspace_identification()
        fitted[key] = peer.system_identification(rank=ORDER)

    for name, fn in (("ours", ours), ("nfoursid", theirs))[:: 1 if r % 2 else -1]:
        start = time.perf_counter()
        fn()
        seconds[name] = time.perf_counter() - start
    ours(weighting="n4sid")
    fitted["ours_n4sid_weighting"] = fitted["ours"]
    ours(refine=False)
    fitted["ours_subspace_only"] = fitted["ours"]
    theirs(raw_frame, "nfoursid_uncentred")
    ours()  # fitted["ours"] back to the timed default fit (deterministic)

    rms, markov, eigs = {}, {}, {}
    for name in ("ours", "ours_n4sid_weighting", "ours_subspace_only"):
        p = fitted[name]
        errors = _one_step_errors(p.A_, p.B_, p.C_, p.D_, p.K_, u_test - p.observation_mean_, y_test - p.action_mean_)
        rms[name], markov[name], eigs[name] = _rms(errors, BURN_IN), rel(p.markov_parameters(20), truth), _eig_error(eig, p.eigenvalues_)
    for name, (u_off, y_off) in (("nfoursid", (u_mean, y_mean)), ("nfoursid_uncentred", (0.0, 0.0))):
        model, cov = fitted[name]
        l = model.c.shape[0]
        K = _steady_state_gain(model.a, model.c, cov[l:, l:], cov[:l, :l], cov[l:, :l])
        errors = _one_step_errors(model.a, model.b, model.c, model.d, K, u_test - u_off, y_test - y_off)
        rms[name] = _rms(errors, BURN_IN)
        markov[name] = rel(markov_parameters(model.a, model.b, model.c, model.d, 20), truth)
        eigs[name] = _eig_error(eig, np.linalg.eigvals(model.a))
    A, B, C, D, Ktrue = system
    rms["true_system"] = _rms(_one_step_errors(A, B, C, D, Ktrue, u_test, y_test), BURN_IN)
    return {"fit_s": seconds, "rms_error": rms, "markov_error": markov, "eigenvalue_error": eigs}


def _n4sid_summary(rows: list[dict], N: int, rounds: int) -> dict:
    """``n4sid_vs_nfoursid``'s entry from its kept rounds: the ratios per round and their spread."""
    def per_round(key, name, ref="nfoursid"):
        return [row[key][name] / row[key][ref] for row in rows]

    spread = lambda xs: {"median": float(np.median(xs)), "min": float(min(xs)), "max": float(max(xs))}  # noqa: E731
    time_ratio, error_ratio = per_round("fit_s", "ours"), per_round("rms_error", "ours")
    error_ratio_n4w = per_round("rms_error", "ours_n4sid_weighting")
    error_ratio_subspace = per_round("rms_error", "ours_subspace_only")
    error_ratio_uncentred = per_round("rms_error", "ours", "nfoursid_uncentred")
    median_error = spread(error_ratio)["median"]
    med = lambda key, name: float(np.median([row[key][name] for row in rows]))  # noqa: E731
    verdict = ("ours predicts at least as well as nfoursid" if median_error <= 1 else
               f"ours predicts WORSE than nfoursid (median RMS ratio {median_error:.4f}, worse in "
               f"{sum(x > 1 for x in error_ratio)} of {len(error_ratio)} data sets)")
    verdict += (f"; median relative eigenvalue error ours {med('eigenvalue_error', 'ours'):.2g} vs nfoursid "
                f"{med('eigenvalue_error', 'nfoursid'):.2g}, Markov-parameter error {med('markov_error', 'ours'):.2g} "
                f"vs {med('markov_error', 'nfoursid'):.2g}; the true system's predictor: "
                f"{spread(per_round('rms_error', 'ours', 'true_system'))['median']:.4f} (ours) and "
                f"{spread(per_round('rms_error', 'nfoursid', 'true_system'))['median']:.4f} (nfoursid) of its RMS")
    common = f"N = {N} train + {N} test samples, order {ORDER}, {HORIZON} block rows, {rounds} data sets"
    return {
        "headline": {
            "n4sid_time_ratio_nfoursid": headline_entry(
                time_ratio, target=None, unit="x",
                note=f"lab N4SID fit time (subspace fit and prediction-error refinement) / nfoursid fit time (subspace "
                     f"fit) on the same data ({common}); < 1 is faster"),
            "n4sid_error_ratio_nfoursid": headline_entry(
                error_ratio, target="<= 1", unit="x",
                note=(f"one-step prediction RMS error on the held-out half, lab (CVA weighting, prediction-error "
                      f"refinement) / nfoursid, both innovation-form steady-state Kalman predictors, first {BURN_IN} "
                      f"steps skipped ({common}): {verdict}; with N4SID weighting the ratio is "
                      f"{spread(error_ratio_n4w)['median']:.4f}, the subspace estimate alone (refine=False) "
                      f"{spread(error_ratio_subspace)['median']:.4f}; against nfoursid given the uncentred data "
                      f"(which have zero mean by construction, so not estimating a mean helps it) "
                      f"{spread(error_ratio_uncentred)['median']:.4f}")),
        },
        "N": N, "rounds": rounds,
        "time_ratio_ours_to_nfoursid": spread(time_ratio),
        "error_ratio_ours_to_nfoursid": spread(error_ratio),
        "error_ratio_ours_n4sid_weighting_to_nfoursid": spread(error_ratio_n4w),
        "error_ratio_ours_subspace_only_to_nfoursid": spread(error_ratio_subspace),
        "error_ratio_ours_to_nfoursid_uncentred": spread(error_ratio_uncentred),
        "error_ratio_ours_to_true_system": spread(per_round("rms_error", "ours", "true_system")),
        "error_ratio_nfoursid_to_true_system": spread(per_round("rms_error", "nfoursid", "true_system")),
        "rounds_detail": rows,
    }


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


@benchmark("hsepsr-scaling", "HSE-PSR fit time at N, 2N and 4N samples and the log-log exponent (expected about 1)")
def hsepsr_scaling(quick: bool) -> dict:
    base = 150 if quick else 2500
    sizes = (base, 2 * base, 4 * base)
    data = {n: _hysteresis(n, 0) for n in sizes}
    timing = side_by_side({f"N={n}": (lambda n=n: HSEPSRPolicy().fit(data[n])) for n in sizes},
                          repeats=repeats_for(quick), warmup=0 if quick else 1)
    logn = np.log(sizes)
    exponent = lambda seconds: float(np.polyfit(logn, np.log(seconds), 1)[0])  # noqa: E731
    per_round = [exponent([timing["times_s"][f"N={n}"][k] for n in sizes]) for k in range(timing["repeats"])]
    medians = [timing["median_s"][f"N={n}"] for n in sizes]
    timing["per_doubling"] = {f"{a}->{b}": m2 / m1 for a, b, m1, m2 in zip(sizes, sizes[1:], medians, medians[1:])}
    timing["seconds_per_1000_samples"] = {f"N={n}": 1000 * m / n for n, m in zip(sizes, medians)}
    timing["exponent_of_medians"] = exponent(medians)
    timing["headline"] = {"hsepsr_fit_scaling": headline_entry(
        per_round, target=None, unit="",
        note=(f"exponent b of fit time ~ N^b, least squares over N = {sizes[0]}, {sizes[1]}, {sizes[2]} "
              f"(median fit times {', '.join(f'{m:.3g}' for m in medians)} s); value and [min, max] over "
              f"{timing['repeats']} interleaved rounds; expected about 1 (linear in N)"))}
    return timing
