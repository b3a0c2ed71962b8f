"""LQR: the MJCF cart-pole linearises to the textbook equations, and the experts balance."""

from __future__ import annotations

import numpy as np
import pytest

import lab
from lab.domains import make_expert
from lab.domains.cartpole import constants as cartpole
from lab.domains.pendulum.experts import balance_expert as pendulum_balance_expert
from lab.experts import LQRPolicy, continuous_from_discrete, discrete_from_continuous, lqr
from lab.rollout import rollout
from tests.conftest import noisy_config


def textbook_cartpole(l: float, m: float, m_c: float, g: float = cartpole.GRAVITY) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time linearisation at the upright of the cart-pole with a uniform pole whose
    centre of mass is l from the pivot (Barto, Sutton & Anderson 1983; Florian 2007), state
    (x, x_dot, theta, theta_dot), theta toward +x."""
    M = m + m_c
    den = l * (4.0 / 3.0 - m / M)
    A = np.array([[0, 1, 0, 0], [0, 0, -m * l * g / (M * den), 0], [0, 0, 0, 1], [0, 0, g / den, 0]], dtype=float)
    B = np.array([[0], [1 / M + m * l / (M**2 * den)], [0], [-1 / (M * den)]])
    return A, B


@pytest.fixture(scope="module")
def cartpole_models():
    env = lab.make("cartpole").unwrapped
    A_d, B_d = env.linearize(np.zeros(4), np.zeros(1))
    A_tb, B_tb = textbook_cartpole(cartpole.POLE_COM_DISTANCE, cartpole.POLE_MASS, cartpole.CART_MASS)
    return env.dt, A_d, B_d, A_tb, B_tb


def _close(actual, expected, rel=0.02):
    # 2 % per entry; structurally zero entries may carry the O(dt) blur of MuJoCo's first-order
    # integrator, bounded by 0.1 % of the matrix's largest entry.
    np.testing.assert_allclose(actual, expected, rtol=rel, atol=1e-3 * np.max(np.abs(expected)))


def test_mjcf_linearisation_matches_textbook_cartpole(cartpole_models):
    dt, A_d, B_d, A_tb, B_tb = cartpole_models
    A_c, B_c = continuous_from_discrete(A_d, B_d, dt)
    _close(A_c, A_tb)
    _close(B_c, B_tb)


def test_lqr_gain_from_mjcf_matches_gain_from_textbook_model(cartpole_models):
    dt, A_d, B_d, A_tb, B_tb = cartpole_models
    Q, R = np.diag(cartpole.Q_DIAG), cartpole.R
    A_c, B_c = continuous_from_discrete(A_d, B_d, dt)
    np.testing.assert_allclose(lqr(A_c, B_c, Q, R, discrete=False).K, lqr(A_tb, B_tb, Q, R, discrete=False).K, rtol=0.02)
    A_tbd, B_tbd = discrete_from_continuous(A_tb, B_tb, dt)
    K_mjcf = lqr(A_d, B_d, Q, R, discrete=True).K
    np.testing.assert_allclose(K_mjcf, lqr(A_tbd, B_tbd, Q, R, discrete=True).K, rtol=0.02)
    assert np.allclose(make_expert("cartpole", lab.make("cartpole")).K, K_mjcf)


def test_discrete_lqr_on_a_scalar_problem_with_known_solution():
    # x' = x + u, Q = R = 1: the Riccati equation S = 1 + S - S^2/(1+S) gives S = golden ratio.
    phi = (1 + np.sqrt(5)) / 2
    solution = lqr([[1.0]], [[1.0]], [[1.0]], 1.0, discrete=True)
    assert solution.S[0, 0] == pytest.approx(phi)
    assert solution.K[0, 0] == pytest.approx(phi / (1 + phi))
    assert abs(solution.closed_loop_eigenvalues[0]) < 1


def test_zoh_discretisation_round_trips():
    A_tb, B_tb = textbook_cartpole(0.75, 0.15, 1.0)
    A_d, B_d = discrete_from_continuous(A_tb, B_tb, 1 / 60)
    A_c, B_c = continuous_from_discrete(A_d, B_d, 1 / 60)
    np.testing.assert_allclose(A_c, A_tb, atol=1e-9)
    np.testing.assert_allclose(B_c, B_tb, atol=1e-9)


def test_lqr_refuses_bad_shapes():
    with pytest.raises(ValueError, match="Q must have shape"):
        lqr(np.eye(2), np.ones((2, 1)), np.eye(3), 1.0, discrete=True)


@pytest.mark.parametrize("theta0", [-0.1, -0.05, 0.05, 0.1])
def test_cartpole_expert_balances_for_60_s_under_sensor_noise(theta0):
    env = lab.make("cartpole", **noisy_config("lab/CartPole-v0"))
    expert = make_expert("cartpole", env)
    traj = rollout(env, expert, steps=3600, seed=0, options={"state": [0.0, 0.0, theta0, 0.0]})
    assert traj.T == 3600 and not traj.info["terminated"]
    assert np.max(np.abs(traj.states[:, 2])) < np.deg2rad(12)
    assert np.max(np.abs(traj.states[:, 0])) < 2.4
    # Settled: the last 10 s stay close to upright despite the noise.
    assert np.max(np.abs(traj.states[-600:, 2])) < 0.05


def test_pendulum_balance_expert_holds_the_upright():
    env = lab.make("pendulum", **noisy_config("lab/Pendulum-v0"))
    expert = pendulum_balance_expert(env)
    for seed, theta0 in enumerate([-0.3, 0.3, 0.1]):
        traj = rollout(env, expert, steps=3600, seed=seed, options={"state": [theta0, 0.0]})
        assert traj.T == 3600
        assert np.all(np.abs(traj.actions) <= 5.0)  # within the torque limit
        assert np.max(np.abs(traj.states[600:, 0])) < 0.05  # upright after 10 s, for 50 s


def test_pendulum_expert_treats_theta_2pi_as_upright():
    policy = LQRPolicy([[10.0, 1.0]], angle_index=[0])
    assert policy.act(np.array([2 * np.pi + 0.01, 0.0])) == pytest.approx(policy.act(np.array([0.01, 0.0])))
