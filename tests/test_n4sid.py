"""Subspace identification of dynamic policies (lab.learners.policy_id: subspace, n4sid).

- A known random LQG controller (python-control), run in closed loop with its plant:
  observations are its inputs, actions its outputs. The identified policy's Markov
  parameters and frequency response match the controller's, and its one-step prediction
  error approaches the Kalman-optimal one (the action noise) as the data grow.
- When the action noise is what excites the loop, plain N4SID is biased (it assumes inputs
  uncorrelated with past output noise) and the predictor-based method is not.
- Eigenvalues of 10 random open-loop systems within 2 %, the order from the singular
  values, and agreement with the ``nfoursid`` package on the same data.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import control
from lab.data import Trajectory
from lab.learners.policy_id.known_systems import (closed_loop, lqg_controller, random_innovation_policy,
                                                  random_plant, simulate_policy, slow_observations)
from lab.learners.policy_id.n4sid import N4SIDPolicy
from lab.learners.policy_id.subspace import (markov_parameters, n4sid, pbsid, prediction_errors,
                                             refine_prediction_error, svc_order)

# --------------------------------------------------------------------------- closed loop (LQG)


def trajectory(o, a) -> Trajectory:
    return Trajectory(t=np.arange(len(o)) * 0.01, observations=o, actions=a)


def relative(a, b) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.fixture(scope="module")
def lqg_results():
    """Per plant: Markov and frequency-response errors at 20 000 samples, and the excess of
    the held-out one-step MSE over the Kalman-optimal MSE at 2 000 and 20 000 samples."""
    n, W, V, nu = 4, 0.1 * np.eye(4), 1.0 * np.eye(2), 0.1  # noisy observations: memory matters
    results = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        plant = random_plant(rng)
        ctrl = lqg_controller(*plant, W, V)
        o_test, a_test, mean_test = closed_loop(plant, ctrl, W, V, nu, 20_000, np.random.default_rng(100 + seed))
        optimal = np.mean((a_test - mean_test) ** 2)  # the innovation: nothing predicts it
        row = {"seed": seed}
        for N in (2_000, 20_000):
            o, a, _ = closed_loop(plant, ctrl, W, V, nu, N, np.random.default_rng(10 * seed + N))
            policy = N4SIDPolicy(order=n, horizon=10).fit(trajectory(o, a))
            mse = np.mean((policy.predict_actions(trajectory(o_test, a_test)) - a_test) ** 2)
            row[f"excess_{N}"] = mse / optimal - 1.0
            if N == 20_000:
                row["markov"] = relative(policy.markov_parameters(30), markov_parameters(*ctrl[:4], 30))
                z = np.exp(1j * np.linspace(0.0, np.pi, 64))
                truth = control.ss(*ctrl[:4], True)
                true_response = np.stack([truth(zk) for zk in z]).reshape(policy.transfer_function(z).shape)
                row["frequency"] = relative(policy.transfer_function(z), true_response)
                row["eig_predictor"] = policy.predictor_radius_
        results.append(row)
    return results


def test_lqg_policy_matches_the_true_controller(lqg_results):
    for row in lqg_results:
        assert row["markov"] < 0.08, row
        assert row["frequency"] < 0.08, row
        assert row["eig_predictor"] < 1.0, row


def test_prediction_error_approaches_the_kalman_optimum(lqg_results):
    small = np.mean([r["excess_2000"] for r in lqg_results])
    large = np.mean([r["excess_20000"] for r in lqg_results])
    # Consistency: the excess error shrinks roughly as 1/N (10x more data), and at 20 000
    # samples the policy predicts within 1 % of the optimal mean squared error.
    assert large < 0.3 * small, lqg_results
    assert all(r["excess_20000"] < 0.01 for r in lqg_results), lqg_results


def test_plain_n4sid_breaks_in_closed_loop_and_pbsid_does_not():
    # The action noise drives the loop (small plant noise), so the observations correlate with
    # past action noise: N4SID's open-loop assumption fails, the predictor-based one holds.
    # N4SID is biased on nearly every data set and now and then identifies a spurious
    # (unstable) mode; over the same 8 data sets PBSID stays within 1 % of the optimal error.
    W, V, nu = 0.01 * np.eye(4), 0.01 * np.eye(2), 1.0
    excess: dict[str, list[float]] = {"pbsid": [], "n4sid": []}
    for seed in range(2):
        plant = random_plant(np.random.default_rng(seed))
        ctrl = lqg_controller(*plant, W, V)
        o_test, a_test, mean_test = closed_loop(plant, ctrl, W, V, nu, 10_000, np.random.default_rng(70 + seed))
        optimal = np.mean((a_test - mean_test) ** 2)
        for data_seed in range(4):
            o, a, _ = closed_loop(plant, ctrl, W, V, nu, 20_000, np.random.default_rng(1000 * seed + data_seed))
            for method in excess:
                # The subspace estimates themselves (a prediction-error refinement is consistent
                # in closed loop and would repair N4SID's bias where it starts near enough).
                policy = N4SIDPolicy(order=4, horizon=10, method=method, refine=False).fit(trajectory(o, a))
                mse = np.mean((policy.predict_actions(trajectory(o_test, a_test)) - a_test) ** 2)
                excess[method].append(mse / optimal - 1.0)
    assert max(excess["pbsid"]) < 0.01, excess
    # N4SID's bias shows on (nearly) every data set, not only where it finds a spurious mode
    # (2 of 8): measured worse than PBSID on 8 of 8, by a median factor of 3.0 in excess error.
    pbsid, n4sid_ = (np.maximum(np.array(excess[m]), 1e-5) for m in ("pbsid", "n4sid"))  # 1e-5: below both's noise
    assert np.sum(n4sid_ > pbsid) >= 7 and np.median(n4sid_ / pbsid) > 1.5, excess
    assert max(excess["n4sid"]) > 0.3, excess


# --------------------------------------------------------------------------- open loop


def random_system(rng: np.random.Generator, n: int, m: int = 2, l: int = 2):
    """Innovation-form system with chosen eigenvalues (|lambda| in 0.5-0.95), random basis."""
    eig: list[complex] = []
    while len(eig) < n:
        r = rng.uniform(0.5, 0.95)
        if n - len(eig) >= 2 and rng.random() < 0.5:
            theta = rng.uniform(0.2, 2.5)
            eig += [r * np.exp(1j * theta), r * np.exp(-1j * theta)]
        else:
            eig.append(r * rng.choice([-1.0, 1.0]))
    J = np.zeros((n, n))
    k = 0
    while k < n:
        if abs(np.imag(eig[k])) > 0:
            a, b = np.real(eig[k]), np.imag(eig[k])
            J[k: k + 2, k: k + 2] = [[a, b], [-b, a]]
            k += 2
        else:
            J[k, k] = np.real(eig[k])
            k += 1
    T = rng.standard_normal((n, n))
    A = T @ J @ np.linalg.inv(T)
    B, C, D = rng.standard_normal((n, m)), rng.standard_normal((l, n)), rng.standard_normal((l, m))
    K = 0.3 * rng.standard_normal((n, l))
    return (A, B, C, D, K), np.array(eig)


def simulate(system, u, rng, noise=0.3):
    A, B, C, D, K = system
    e = noise * rng.standard_normal((u.shape[0], C.shape[0]))
    x, y = np.zeros(A.shape[0]), np.zeros((u.shape[0], C.shape[0]))
    for t in range(u.shape[0]):
        y[t] = C @ x + D @ u[t] + e[t]
        x = A @ x + B @ u[t] + K @ e[t]
    return y


def eigenvalue_error(true, estimated) -> float:
    """Largest relative error after matching eigenvalues one to one."""
    rows, cols = linear_sum_assignment(np.abs(true[:, None] - estimated[None, :]))
    return float(np.max(np.abs(true[rows] - estimated[cols]) / np.abs(true[rows])))


@pytest.fixture(scope="module")
def random_systems():
    out = []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        n = (2, 3, 4)[seed % 3]
        system, eig = random_system(rng, n)
        u = rng.standard_normal((10_000, 2))
        out.append((system, eig, u, simulate(system, u, rng)))
    return out


def test_eigenvalues_of_10_random_systems_within_2_percent(random_systems):
    errors = []
    for system, eig, u, y in random_systems:
        policy = N4SIDPolicy(order=len(eig), horizon=10, method="n4sid").fit(trajectory(u, y))
        errors.append(eigenvalue_error(eig, policy.eigenvalues_))
        np.testing.assert_allclose(policy.markov_parameters(1)[0], system[3], atol=0.03)  # D
    assert max(errors) < 0.02, np.round(errors, 4)


def test_order_from_the_singular_values(random_systems):
    for system, eig, u, y in random_systems:
        assert n4sid([u], [y], 10, "auto").order == len(eig)
        assert pbsid([u], [y], 10, "auto").order == len(eig)
    # The criterion itself: a clear drop after three correlations, noise after.
    assert svc_order(np.array([0.99, 0.9, 0.7, 0.05, 0.04, 0.03]), 5000, 4, 5) == 3


def test_agrees_with_nfoursid_on_the_same_data(random_systems):
    pd = pytest.importorskip("pandas")
    nfoursid = pytest.importorskip("nfoursid.nfoursid")
    for system, eig, u, y in random_systems[:5]:
        u, y = u[:3000], y[:3000]  # nfoursid's SVD keeps an N x N factor: keep N small
        frame = pd.DataFrame(np.hstack([u, y]), columns=["u0", "u1", "y0", "y1"])
        peer = nfoursid.NFourSID(frame, output_columns=["y0", "y1"], input_columns=["u0", "u1"], num_block_rows=10)
        peer.subspace_identification()
        theirs, _ = peer.system_identification(rank=len(eig))
        ours = N4SIDPolicy(order=len(eig), horizon=10, method="n4sid", refine=False).fit(trajectory(u, y))
        # The input-output behaviour of the two subspace estimates: much closer to each other
        # than either is to the truth.
        truth = markov_parameters(*system[:4], 20)
        theirs_markov = markov_parameters(theirs.a, theirs.b, theirs.c, theirs.d, 20)
        assert relative(ours.markov_parameters(20), theirs_markov) < 0.01
        assert relative(ours.markov_parameters(20), truth) < 0.03
        # Eigenvalues: within 2 %, or (a weakly excited mode at this N) no further apart than
        # twice the larger of the two estimation errors.
        theirs_eig = np.linalg.eigvals(theirs.a)
        apart = eigenvalue_error(theirs_eig, ours.eigenvalues_)
        spread = max(eigenvalue_error(eig, ours.eigenvalues_), eigenvalue_error(eig, theirs_eig))
        assert apart < max(0.02, 2 * spread), (apart, spread)


# --------------------------------------------------------------------------- the policy face


def test_filter_uses_the_executed_actions_and_the_steady_state_gain(random_systems):
    system, eig, u, y = random_systems[0]
    policy = N4SIDPolicy(order=len(eig), horizon=10, method="n4sid").fit(trajectory(u, y))
    # K is the steady-state Kalman gain: the predictor A - K C is stable and the gain solves
    # the Riccati equation's fixed point for the identified noise model.
    assert policy.predictor_radius_ < 1.0
    policy.reset()
    first = policy.act(u[0])
    policy.observe(y[0])
    second = policy.act(u[1])
    policy.reset()
    policy.act(u[0])
    policy.observe(y[0] + 1.0)  # a different executed action moves the state by K
    moved = policy.act(u[1])
    np.testing.assert_allclose(moved - second, policy.C_ @ policy.K_ @ np.ones(2), rtol=1e-9)
    np.testing.assert_allclose(first, policy.D_ @ (u[0] - policy.observation_mean_) + policy.action_mean_)
    with pytest.raises(ValueError, match="without a preceding act"):
        policy.reset()
        policy.observe(y[0])


def test_statespace_export_and_means(random_systems):
    system, eig, u, y = random_systems[1]
    offset_u, offset_y = np.array([5.0, -2.0]), np.array([10.0, 1.0])
    policy = N4SIDPolicy(order=len(eig), horizon=10).fit(trajectory(u + offset_u, y + offset_y))
    np.testing.assert_allclose(policy.observation_mean_, u.mean(0) + offset_u)
    ss = policy.to_statespace()
    np.testing.assert_allclose(np.sort_complex(ss.poles()), np.sort_complex(policy.eigenvalues_))
    # Offsets are learned: predictions on the shifted data match the unshifted ones (to the
    # prediction-error refinement's stopping tolerance: its two minima agree to ~2e-6 here).
    plain = N4SIDPolicy(order=len(eig), horizon=10).fit(trajectory(u, y))
    np.testing.assert_allclose(policy.predict_actions(trajectory(u + offset_u, y + offset_y)) - offset_y,
                               plain.predict_actions(trajectory(u, y)), atol=2e-5)


# --------------------------------------------------------------------------- prediction-error refinement


def _predictor_loop(A, B, C, D, K, u, y):
    z, errors = np.zeros(A.shape[0]), np.empty_like(y)
    for t in range(len(y)):
        errors[t] = y[t] - C @ z - D @ u[t]
        z = A @ z + B @ u[t] + K @ errors[t]
    return errors


def test_prediction_errors_are_the_predictor_recursion(random_systems):
    system, eig, u, y = random_systems[2]
    model = n4sid([u], [y], 10, len(eig))  # a Kalman predictor: stable, so rounding does not grow
    u, y = u[:500], y[:500]
    parts = (model.A, model.B, model.C, model.D, model.K)
    expected = np.concatenate([_predictor_loop(*parts, u, y), _predictor_loop(*parts, u[:200], y[:200])])
    errors = prediction_errors(*parts, [u, u[:200]], [y, y[:200]])
    np.testing.assert_allclose(errors, expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(prediction_errors(*parts, [u, u[:200]], [y, y[:200]], skip=30),
                                  np.concatenate([errors[30:500], errors[530:]]))


def test_prediction_errors_stay_exact_at_high_order_with_slow_poles():
    """Order 10, every pole at 0.99-0.995 (a 60 Hz policy's): where a transfer-function form
    of the predictor loses all accuracy, the recursion does not."""
    rng = np.random.default_rng(5)
    n, m, l = 10, 4, 1
    T = rng.standard_normal((n, n))
    Abar = T @ np.diag(rng.uniform(0.99, 0.995, n) * rng.choice([-1.0, 1.0], n)) @ np.linalg.inv(T)
    B, C, D, K = (rng.standard_normal(shape) for shape in ((n, m), (l, n), (l, m), (n, l)))
    A = Abar + K @ C  # so that the predictor A - K C is Abar
    u, y = rng.standard_normal((3000, m)), rng.standard_normal((3000, l))
    expected = _predictor_loop(A, B, C, D, K, u, y)
    np.testing.assert_allclose(prediction_errors(A, B, C, D, K, [u], [y]), expected, rtol=1e-9,
                               atol=1e-9 * np.abs(expected).max())


def test_prediction_error_refinement_predicts_held_out_data_better(random_systems):
    """From the N4SID estimate on 1500 samples, the refined model never predicts its training
    data worse, and predicts the held-out rest better on most systems and on the median (the
    maximum-likelihood estimate is efficient, the subspace one is not)."""
    ratios = []
    for system, eig, u, y in random_systems:
        train, test = slice(0, 1500), slice(1500, None)
        start = n4sid([u[train]], [y[train]], 10, len(eig))
        refined = refine_prediction_error(start, [u[train]], [y[train]])
        assert refined is not start

        def mse(model, part):
            return float(np.mean(prediction_errors(model.A, model.B, model.C, model.D, model.K, [u[part]],
                                                   [y[part]])[50:] ** 2))

        assert mse(refined, train) <= mse(start, train)
        ratios.append(mse(refined, test) / mse(start, test))
    assert np.median(ratios) < 1.0 and np.mean(np.array(ratios) < 1.0) >= 0.7, np.round(ratios, 4)


def test_default_policy_reaches_the_innovation_floor_under_strong_slow_inputs():
    """Open loop, one policy output, observations 20-50x the innovation's scale: the default
    policy (PBSID + prediction-error refinement) predicts held-out actions within 3 % (median) and
    8 % (worst of 8) of the innovation's standard deviation, the Kalman-optimal error (23
    parameters on 2500 samples cost ~0.5 %). Refining on the errors of the predictor's start-up
    from ``z = 0`` as well trades the steady state for the transient: median 1.05, worst 1.17 on
    these systems without ``skip=horizon``. experiments/n4sid_optimum.py has the wider table."""
    noise, T, ratios = 0.1, 2500, []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        system = random_innovation_policy(rng)
        o = slow_observations(rng, 2 * T + 200, 2, scale=(2.0, 5.0)[seed % 2])
        a = simulate_policy(system, o, rng, noise)
        o, a = o[200:], a[200:]  # stationary from the first training sample
        policy = N4SIDPolicy().fit(trajectory(o[:T], a[:T]))
        error = policy.predict_actions(trajectory(o[T:], a[T:])) - a[T:]
        ratios.append(float(np.sqrt(np.mean(error[50:] ** 2)) / noise))  # the test's own start-up left out
    assert np.median(ratios) < 1.03 and max(ratios) < 1.08, np.round(ratios, 3)
