"""Continuous-time TD (lab.learners.ctd): the TD machinery, the value-gradient policy, and a
short online run on the MJCF pendulum."""

from __future__ import annotations

import numpy as np
import pytest

import lab
import lab.harness  # installs lab_experiments, the experiment helpers' package
from lab.domains.pendulum.dynamics import PendulumDynamics
from lab.learners.ctd.actor import LowPassNoise
from lab.learners.ctd.agent import CTDAgent, value_gradient_action
from lab.learners.ctd.critics import FieldTDCritic, LinearCritic, PeriodicRBF, RFWRCritic, td_error
from lab.learners.ctd.models import RFWRModel
from lab.learners.ctd.state import wrap_state
from lab.rollout import rollout
from lab_experiments._swingup import ONE_FIT_CRITIC, RBF_CRITIC_ETA

DT, TAU, KAPPA = 1.0 / 60.0, 1.0, 0.1
U_MAX = 5.0  # the pendulum's torque limit (Doya 2000)
PENDULUM = {"dt": DT, "u_max": U_MAX}  # what CTDAgent must be told of the pendulum


def _quadratic_features(x):
    x = float(np.ravel(x)[0])
    return np.array([x * x, x, 1.0]), np.array([[2.0 * x], [1.0], [0.0]])


def test_td_error_euler_form():
    # r + [(1 - dt/tau) V - V_prev] / dt
    assert td_error(0.5, 2.0, 3.0, 0.1, 1.0) == pytest.approx(0.5 + (0.9 * 3.0 - 2.0) / 0.1)


def test_linear_critic_converges_to_known_value_of_linear_system():
    """x_dot = -a x, r = -x^2: V(x) = -x^2 / (2a + 1/tau) in continuous time.

    With the trapezoidal step reward and V = -k x^2 exactly representable, the Euler TD fixed
    point is k_dt = dt (1 + rho^2)/2 / (1 - (1 - dt/tau) rho^2), rho = e^{-a dt}: 0.33522 for
    a = 1 against the continuous 1/3 (0.57 % apart, the O(dt^2)-per-step discretisation error).
    The system is deterministic, so the critic with traces should reach k_dt to ~1e-6; we allow
    1e-4 on k and 1e-4 on the other weights, and 1 % against the continuous value.
    """
    a = 1.0
    critic = LinearCritic(_quadratic_features, 3, eta=10.0)
    rng = np.random.default_rng(0)
    rho = np.exp(-a * DT)
    for _ in range(200):  # 200 trials of 2 s from x0 ~ U(-1, 1)
        critic.reset()
        x = rng.uniform(-1.0, 1.0)
        for _ in range(120):
            xn = x * rho
            critic.update(np.array([x]), 0.5 * (-x * x - xn * xn), np.array([xn]), dt=DT, tau=TAU, kappa=KAPPA)
            x = xn
    k_dt = DT * (1 + rho**2) / 2 / (1 - (1 - DT / TAU) * rho**2)
    k_exact = 1.0 / (2 * a + 1 / TAU)
    assert critic.w_[0] == pytest.approx(-k_dt, abs=1e-4)
    np.testing.assert_allclose(critic.w_[1:], 0.0, atol=1e-4)
    assert -critic.w_[0] == pytest.approx(k_exact, rel=0.01)
    assert critic.value(np.array([0.5])) == pytest.approx(-k_exact * 0.25, rel=0.01)
    np.testing.assert_allclose(critic.gradient(np.array([0.5])), [-2 * k_exact * 0.5], rtol=0.01)


def _train_on_a_damped_oscillator(critic, trajectories: int, seed: int = 0):
    """``x_dot = A x`` (a damped oscillator, the fixed policy folded in), ``r = -xᵀ Q x``:
    3 s trajectories from ``x0 ~ U(-1, 1)²``, stepped exactly at Δt = 1/60 s. Returns the
    states of a 17 x 17 grid over [-0.8, 0.8]² and the true ``V = -xᵀ P x`` there, with P from
    the Lyapunov equation of ``A - I/(2τ)``. A critic with an end-of-trial fit
    (``end_trial``) runs it after each trajectory."""
    import scipy.linalg

    A, Q = np.array([[0.0, 1.0], [-1.0, -0.5]]), 0.5 * np.eye(2)
    P = scipy.linalg.solve_continuous_lyapunov((A - np.eye(2) / (2 * TAU)).T, -Q)
    step = scipy.linalg.expm(A * DT)
    rng = np.random.default_rng(seed)
    for _ in range(trajectories):
        critic.reset()
        x = rng.uniform(-1.0, 1.0, 2)
        for _ in range(180):
            xn = step @ x
            critic.update(x, float(-x @ Q @ x), xn, dt=DT, tau=TAU, kappa=KAPPA)
            x = xn
        getattr(critic, "end_trial", lambda: None)()
    g = np.linspace(-0.8, 0.8, 17)
    grid = np.array([[a, b] for a in g for b in g])
    return grid, -np.einsum("ni,ij,nj->n", grid, P, grid)


def _grid_error(critic, grid, truth) -> float:
    return float(np.sqrt(np.mean((np.array([critic.value(x) for x in grid]) - truth) ** 2)))


def test_field_td_critic_learns_a_linear_systems_quadratic_value():
    """RFWR's fields learned by the TD gradient step (issue 38): after 200 trajectories the
    grid RMSE against the true V is below 0.04, a fifth of V = 0's 0.20 (measured: 0.018 with
    15 fields at D = 10, η = 5; 0.041 after 50 trajectories, so the bound is also a rate)."""
    critic = FieldTDCritic(eta=5.0, norm_in=(1.0, 1.0), init_D=10.0)
    grid, truth = _train_on_a_damped_oscillator(critic, 200)
    error = _grid_error(critic, grid, truth)
    assert float(np.sqrt(np.mean(truth**2))) > 0.19  # V = 0's error: the scale of the bound
    assert error < 0.04 and 5 <= critic.n_fields <= 40
    again = FieldTDCritic(eta=5.0, norm_in=(1.0, 1.0), init_D=10.0)
    _train_on_a_damped_oscillator(again, 200)
    assert np.array_equal(again.params_, critic.params_) and np.array_equal(again.centers_, critic.centers_)


def test_replayed_lambda_returns_learn_a_linear_systems_quadratic_value():
    """001's learner's RFWR critic (issue 38: 3 passes over the last 6 trials' λ-returns at each
    trial's end, ``_swingup.RFWR_CRITIC``) on the damped oscillator: after 60 trajectories its
    grid RMSE against the true V is below 0.095, half of V = 0's 0.20, and below 3/4 of the
    critic before issue 38 (one fit per trial). Measured: 0.079 against 0.130 (0.107 against
    0.156 after 10); deterministic."""
    from lab_experiments._swingup import rfwr_critic

    grid, truth = _train_on_a_damped_oscillator(replayed := rfwr_critic(seed=0), 60)
    _, _ = _train_on_a_damped_oscillator(one_fit := rfwr_critic(seed=0, **ONE_FIT_CRITIC), 60)
    error, before = _grid_error(replayed, grid, truth), _grid_error(one_fit, grid, truth)
    assert float(np.sqrt(np.mean(truth**2))) > 0.19  # V = 0's error: the scale of the bound
    assert error < 0.095 and error < 0.75 * before, (error, before)
    _train_on_a_damped_oscillator(again := rfwr_critic(seed=0), 60)
    assert _grid_error(again, grid, truth) == error and again.rfwr_.n_updates_ == replayed.rfwr_.n_updates_


def test_field_td_critic_gradient_is_its_values_and_a_new_field_keeps_v():
    critic = FieldTDCritic(eta=5.0, norm_in=(1.0, 3.0), init_D=25.0)
    _train_on_a_damped_oscillator(critic, 20, seed=3)
    for x in (np.array([0.1, -0.2]), np.array([-0.35, 0.6])):
        h = 1e-6
        numeric = [(critic.value(x + h * e) - critic.value(x - h * e)) / (2 * h) for e in np.eye(2)]
        np.testing.assert_allclose(critic.gradient(x), numeric, rtol=1e-5, atol=1e-8)
    far = np.array([3.0, 3.0])  # no field near: V = 0 and nothing is covered there
    assert not critic.covers(far) and critic.value(far) == 0.0 and np.array_equal(critic.gradient(far), [0.0, 0.0])
    edge = np.array([0.9, 0.0])
    before, fields = critic.value(edge), critic.n_fields
    critic._add_field(edge)
    assert critic.n_fields == fields + 1 and critic.value(edge) == pytest.approx(before, abs=1e-12)


def test_linear_critic_trace_follows_euler_equations():
    critic = LinearCritic(_quadratic_features, 3, eta=2.0)
    x0, x1 = np.array([1.0]), np.array([0.9])
    delta = critic.update(x0, 0.3, x1, dt=DT, tau=TAU, kappa=KAPPA)
    phi0 = _quadratic_features(x0)[0]
    assert delta == pytest.approx(0.3)  # w = 0
    np.testing.assert_allclose(critic.e_, DT * phi0)
    np.testing.assert_allclose(critic.w_, DT * 2.0 * 0.3 * DT * phi0)
    e1 = critic.e_.copy()
    critic.update(x1, 0.0, x1, dt=DT, tau=TAU, kappa=KAPPA)
    np.testing.assert_allclose(critic.e_, e1 * (1 - DT / KAPPA) + DT * _quadratic_features(x1)[0])
    critic.reset()
    np.testing.assert_array_equal(critic.e_, 0.0)


def test_periodic_rbf_gradient_and_wrap():
    f = PeriodicRBF(9, 7)
    x = np.array([0.3, -1.1])
    phi, dphi = f(x)
    assert phi.sum() == pytest.approx(1.0)
    eps = 1e-6
    for j in range(2):
        dx = np.zeros(2)
        dx[j] = eps
        np.testing.assert_allclose((f(x + dx)[0] - f(x - dx)[0]) / (2 * eps), dphi[:, j], atol=1e-6)
    # no seam: theta = pi - 1e-9 and -pi + 1e-9 are neighbours
    np.testing.assert_allclose(f(np.array([np.pi - 1e-9, 0.0]))[0], f(np.array([-np.pi + 1e-9, 0.0]))[0], atol=1e-7)


def test_periodic_rbf_stays_finite_far_off_its_grid_and_compiled_features_agree():
    """Far beyond the grid every exp(−q) underflows; the features are then the nearest
    centres' (on the grid's edge), not 0/0 (the ablation's RBF runs once died of it). The compiled
    features (lab.learners.ctd.compiled) are the same to rounding."""
    from lab.learners.ctd.compiled import rbf_features

    f = PeriodicRBF()
    for x in ([0.3, -1.1], [np.pi - 1e-9, 3.0], [2.0, 60.0], [-1.0, -1e3]):
        x = np.array(x)
        phi, dphi = f(x)
        assert np.all(np.isfinite(phi)) and np.all(np.isfinite(dphi)), x
        assert phi.sum() == pytest.approx(1.0)
        fast_phi, fast_dphi = np.empty_like(phi), np.empty_like(dphi)
        rbf_features(x, f.centers, f.widths, fast_phi, fast_dphi)
        np.testing.assert_allclose(fast_phi, phi, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(fast_dphi, dphi, rtol=1e-12, atol=1e-15)
    # The Gaussians are separable, so far above the grid all weight sits on its top row of θ̇,
    # spread over θ as it is at any θ̇.
    far = f(np.array([2.0, 60.0]))[0].reshape(15, 15)  # [θ centre, θ̇ centre]
    near = f(np.array([2.0, 0.0]))[0].reshape(15, 15)
    np.testing.assert_allclose(far[:, -1], near.sum(axis=1), rtol=1e-9)
    assert far[:, :-1].max() < 1e-40


def test_low_pass_noise_draws_are_the_calls_values():
    one, many = (LowPassNoise(0.5, 0.1, DT, np.random.default_rng(4)) for _ in range(2))
    calls = [one() for _ in range(50)]
    np.testing.assert_array_equal(many.draws(30), calls[:30])
    np.testing.assert_array_equal(many.draws(20), calls[30:])
    assert many.n == one.n


def test_value_gradient_policy_sign_and_saturation():
    """True model (df/du = (0, 1/(m l^2)) = (0, 1)) and a hand-written value near the top,
    V = -(theta^2 + theta theta_dot + 0.5 theta_dot^2) (peaked at rest upright): dV/dtheta_dot
    = -(theta + theta_dot), so u = 5 tanh(-(theta + theta_dot)/c) pushes back towards upright."""
    model = PendulumDynamics()
    np.testing.assert_allclose(model.jacobian_u(np.zeros(2), np.zeros(1)), [[0.0], [1.0]])

    def grad(x):
        th, om = x
        return np.array([-(2 * th + om), -(th + om)])

    c = 0.1
    for th, om, sign in [(0.2, 0.0, -1), (-0.2, 0.0, 1), (0.0, 1.0, -1), (0.1, -0.3, 1)]:
        x = np.array([th, om])
        u = value_gradient_action(grad(x), model.jacobian_u(x, 0.0), u_max=5.0, c=c)
        assert u.shape == (1,) and np.sign(u[0]) == sign
    # far from V's flat region it saturates at +-u_max
    u = value_gradient_action(grad(np.array([1.0, 0.0])), [0.0, 1.0], u_max=5.0, c=c)
    assert u[0] == pytest.approx(-5.0, abs=1e-6)
    # in the linear regime u ~ u_max g / c
    u = value_gradient_action(grad(np.array([1e-4, 0.0])), [0.0, 1.0], u_max=5.0, c=c)
    assert u[0] == pytest.approx(-5.0 * 1e-4 / c, rel=1e-6)
    # a V that does not depend on theta_dot gives no torque (df/du has no theta component)
    assert value_gradient_action([-np.sin(1.0), 0.0], [0.0, 1.0], u_max=5.0, c=c)[0] == 0.0
    with pytest.raises(ValueError):
        value_gradient_action([1.0, 2.0, 3.0], [0.0, 1.0], u_max=5.0, c=c)


def test_agent_value_gradient_action_uses_critic_and_model():
    # V = w^T phi with phi = (theta^2, theta_dot^2, theta theta_dot); dV/dtheta_dot = 2 w1 om + w2 th
    def feats(x):
        th, om = x
        return np.array([th * th, om * om, th * om]), np.array([[2 * th, 0.0], [0.0, 2 * om], [om, th]])

    critic = LinearCritic(feats, 3, w0=[-1.0, -0.5, -1.0])
    agent = CTDAgent(**PENDULUM, critic=critic, model=PendulumDynamics(), control="value_gradient", seed=0)
    x = np.array([0.05, 0.0])
    expected = 5.0 * np.tanh((-1.0 * 0.05) / 0.1)
    np.testing.assert_allclose(agent.value_gradient_action(x), [expected])
    # the wrap: theta = 0.05 + 2 pi is the same state
    np.testing.assert_allclose(agent.value_gradient_action(x + [2 * np.pi, 0.0]), [expected])


def test_wrap_state():
    np.testing.assert_allclose(wrap_state([np.pi, 1.0]), [-np.pi, 1.0])
    np.testing.assert_allclose(wrap_state([-np.pi - 0.1, 0.0]), [np.pi - 0.1, 0.0])


def test_low_pass_noise_is_seeded_and_has_stated_std():
    a = LowPassNoise(0.5, 0.1, DT, np.random.default_rng(3))
    b = LowPassNoise(0.5, 0.1, DT, np.random.default_rng(3))
    xa = np.array([a() for _ in range(20000)])
    np.testing.assert_array_equal(xa, [b() for _ in range(20000)])
    assert xa.std() == pytest.approx(0.5, rel=0.1)  # ~60 correlation times per 1000 steps
    lag1 = np.corrcoef(xa[:-1], xa[1:])[0, 1]
    assert lag1 == pytest.approx(np.exp(-DT / 0.1), abs=0.02)


def test_rfwr_model_learns_pendulum_dynamics_and_control_gain():
    true = PendulumDynamics()
    model = RFWRModel()
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(-np.pi, np.pi, 3000), rng.uniform(-6, 6, 3000)])
    U = rng.uniform(-5, 5, (3000, 1))
    for x, u in zip(X, U):
        xn = wrap_state(x + DT * true.predict(x, u))  # one Euler step, wrapped
        model.update(x, u, xn, dt=DT)
    # held-out points inside the sampled box: theta_ddot spans about +-15 rad/s^2
    T = np.column_stack([rng.uniform(-2.5, 2.5, 100), rng.uniform(-5, 5, 100)])
    TU = rng.uniform(-4, 4, (100, 1))
    err = np.array([model.predict(x, u) - true.predict(x, u) for x, u in zip(T, TU)])
    rmse = np.sqrt(np.mean(err**2, axis=0))
    assert rmse[0] < 1e-6  # theta_dot -> theta_dot is linear: exact in every local model
    assert rmse[1] < 0.5  # 0.24 measured
    J = np.array([model.jacobian_u(x, u)[:, 0] for x, u in zip(T, TU)])
    np.testing.assert_allclose(J[:, 0], 0.0, atol=1e-6)
    assert J[:, 1].mean() == pytest.approx(1.0, abs=0.05)  # 1/(m l^2)
    assert np.all(np.abs(J[:, 1] - 1.0) < 0.3)


def _run(seed: int, trials: int, seconds: float):
    env = lab.make("pendulum", episode_seconds=seconds)
    agent = CTDAgent(**PENDULUM, critic=RFWRCritic(), model=PendulumDynamics(), control="actor", seed=seed)
    actions = []
    for trial in range(trials):
        tr = rollout(env, agent, steps=int(seconds * 60), seed=trial)
        actions.append(tr.actions)
    agent.end_trial()
    return agent, np.concatenate(actions)


def test_ctd_agent_on_pendulum_is_deterministic_and_finite():
    """Three 10 s trials, RFWR critic and the true model (~3 s). Only determinism and
    finiteness are asserted here (that the critic learns is tested against the true value
    function below). We looked for a learning check that holds in 30 s and would
    fail if learning were broken, and found none: mean |δ| per trial falls (2.42, 0.97, 0.82
    for seed 1), but with the critic switched off (δ = r) it also "falls" (0.97, 0.65, 0.93),
    and the frozen critic's TD residual on the last trial beats V = 0 for seeds 1 and 3 but
    not 2. Swing-up (T_up) is not learned in 30 s either; both are left to the experiments."""
    agent, actions = _run(seed=1, trials=3, seconds=10.0)
    _, actions_again = _run(seed=1, trials=3, seconds=10.0)
    np.testing.assert_array_equal(actions, actions_again)
    assert np.all(np.isfinite(actions)) and np.all(np.abs(actions) <= 5.0)
    assert len(agent.trials_) == 3
    assert all(np.isfinite(t["mean_abs_td"]) and t["steps"] == 600 for t in agent.trials_)
    _, different = _run(seed=2, trials=1, seconds=2.0)
    assert not np.array_equal(different, actions[: len(different)])


def test_replayed_lambda_returns_bring_the_rfwr_critic_nearer_the_value_it_follows():
    """Issue 38's replayed λ-returns on a 2 s path along which r = -0.5 always (so V = -0.5 τ
    = -0.5 everywhere, the λ-returns' fixed point). RFWR's averaged targets approach it slowly;
    three passes over the last three trials, the targets recomputed each time, faster. Measured
    after 4 trials, the mean |V + 0.5| over the path: 0.406 with one fit per trial (RFWRCritic's
    default, the critic before issue 38), 0.345 replayed; we assert a gap of at least 0.03, and the same order after 8."""
    path = np.column_stack([np.linspace(-1.0, 1.0, 121), np.zeros(121)])

    def error(trials: int, **replay) -> float:
        critic = RFWRCritic(seed=0, **replay)
        for _ in range(trials):
            critic.record(path[:-1], np.full(120, -0.5), path[1:], dt=DT, tau=TAU, kappa=KAPPA)
            critic.end_trial()
        return float(np.mean(np.abs(np.array([critic.value(x) for x in path]) + 0.5)))

    replay = {"replay_trials": 3, "replay_passes": 3}
    assert error(4, **replay) < error(4) - 0.03
    assert error(8, **replay) < error(8) < error(4)
    assert error(4, **replay) == error(4, **replay)  # deterministic
    with pytest.raises(ValueError, match="replay_passes must be an integer >= 1, got 0"):
        RFWRCritic(replay_passes=0)


def test_agent_validates_arguments():
    with pytest.raises(ValueError):
        CTDAgent(**PENDULUM, control="greedy")
    with pytest.raises(ValueError):
        CTDAgent(**PENDULUM, model="learned")
    with pytest.raises(ValueError, match="model must be 'rfwr' or a model object"):
        CTDAgent(**PENDULUM, model="true")  # the true dynamics are the domain's: pass them as a model
    with pytest.raises(ValueError):
        CTDAgent(dt=0.2, u_max=U_MAX, kappa=0.1)
    with pytest.raises(TypeError):
        CTDAgent()  # the control period and the action limit are the system's: no defaults
    with pytest.raises(ValueError):
        RFWRCritic(trace_steps=-1)


def test_rfwr_critic_moves_towards_td_target_and_trace_queue_runs():
    for steps in (0, 3):
        critic = RFWRCritic(target="td", trace_steps=steps)
        xs = [np.array([0.1 * k, 0.5]) for k in range(40)]
        for _ in range(20):
            critic.reset()
            for a, b in zip(xs[:-1], xs[1:]):
                delta = critic.update(a, -0.5, b, dt=DT, tau=TAU, kappa=KAPPA)
                assert np.isfinite(delta)
        # constant reward -0.5 along the path: V -> -0.5 tau (within the clip), never positive
        v = critic.value(xs[5])
        assert -1.0 <= v < 0.0


def test_ctd_with_doyas_rbf_critic_and_the_true_model_learns_the_swing_up():
    """The CTD machinery on the real task: Doya's (2000) setup of a linear critic on normalised
    periodic RBFs and the value-gradient policy with the true model, 25 trials of 20 s from
    near hanging. Measured (seeds 0-2): time up (|theta| < pi/4) ~0-1 s over trials 1-5,
    7.8-11.5 s over trials 21-25; a broken TD error, gradient or policy sign stays near 0."""
    features = PeriodicRBF()
    critic = LinearCritic(features, features.n_features, eta=RBF_CRITIC_ETA)
    _assert_swing_up_is_learned(CTDAgent(**PENDULUM, critic=critic, model=PendulumDynamics(), control="value_gradient",
                                         seed=1))


def test_rfwr_critic_fits_lambda_returns_at_the_end_of_a_trial():
    """Constant reward -0.5 along a 2 s path, 5 passes: the lambda-return critic's value falls
    every pass (measured -0.050 ... -0.086) and four times faster than TD(0) targets (-0.019);
    both are still far from the converged ~-0.43 because kappa = 0.1 s bootstraps heavily."""
    xs = [np.array([0.1 * k, 0.5]) for k in range(120)]
    values = {}
    for target in ("td", "lambda_return"):
        critic = RFWRCritic(target=target)
        values[target] = []
        for _ in range(5):
            critic.reset()
            for a, b in zip(xs[:-1], xs[1:]):
                critic.update(a, -0.5, b, dt=DT, tau=TAU, kappa=KAPPA)
            critic.end_trial()
            values[target].append(critic.value(xs[5]))
    lam = values["lambda_return"]
    assert all(later < earlier for earlier, later in zip(lam[1:], lam[2:]))
    assert -0.5 < lam[-1] < -0.05
    assert lam[-1] < 3 * values["td"][-1] < 0


def test_ctd_with_an_rfwr_critic_learns_the_swing_up():
    """001's setup for the critic (RFWR) with the true model and the value-gradient policy:
    25 trials of 20 s. Measured (seed 1): time up 0 s over trials 1-5, ~9.5 s over 21-25."""
    _assert_swing_up_is_learned(CTDAgent(**PENDULUM, critic=RFWRCritic(), model=PendulumDynamics(),
                                         control="value_gradient", seed=1))


def _assert_swing_up_is_learned(agent) -> None:
    """25 trials of 20 s on the MJCF pendulum: time up (|theta| < pi/4) must start near 0 and
    rise by more than 4 s over the last five trials."""
    import lab
    from lab.rollout import rollout

    env = lab.make("pendulum", max_episode_steps=20 * 60)
    time_up = []
    for trial in range(25):
        traj = rollout(env, agent, steps=20 * 60, seed=trial)
        agent.end_trial()
        time_up.append(float(np.mean(np.abs(traj.states[:, 0]) < np.pi / 4) * 20.0))
    assert np.mean(time_up[:5]) < 2.0
    assert np.mean(time_up[-5:]) > np.mean(time_up[:5]) + 4.0, time_up


def test_rfwr_critic_cache_never_returns_a_value_from_before_an_update():
    """The critic remembers V, ∂V/∂x and coverage of its last two states; every RFWR update
    (per-step TD, trace queue, end-of-trial fit, or an outside one) must invalidate them."""
    critic = RFWRCritic(target="td", trace_steps=2)
    xs = [np.array([0.05 * k, 0.5]) for k in range(120)]
    for _ in range(4):
        critic.reset()
        for a, b in zip(xs[:-1], xs[1:]):
            critic.update(a, 0.3, b, dt=DT, tau=TAU, kappa=KAPPA)
            for x in (a, b):
                assert critic.value(x) == float(np.clip(critic.rfwr_.predict(x)[0], -1.0, 1.0))
                np.testing.assert_array_equal(critic.gradient(x), critic.rfwr_.predict_jacobian(x)[0])
    x = xs[10]
    before = critic.value(x)
    critic.rfwr_.update(x, [before + 0.5])  # from outside the critic
    assert critic.value(x) == float(np.clip(critic.rfwr_.predict(x)[0], -1.0, 1.0)) != before


def _compiled_and_python_runs(options: dict, *, trials: int, steps: int):
    """The same seeded learning run (real trials, one mental trial after each) of
    ``swingup_agent(**options)`` with the compiled step and with the Python step: ``[(curves,
    agent), (curves, agent)]``, compiled first."""
    from lab.learners.ctd.dyna import learning_run
    from lab_experiments._swingup import swingup_agent

    env = lab.make("pendulum", max_episode_steps=steps)
    runs = []
    for compiled_step in (True, False):
        agent = swingup_agent(seed=3, **options)
        agent.use_compiled_step = compiled_step
        assert agent.compiled_step_applies() is compiled_step
        curves = learning_run(env, agent, trials=trials, steps=steps, mental_trials=1, mental_start=(np.pi, 0.05),
                              seed=3)
        runs.append((curves, agent))
    return runs


@pytest.mark.parametrize("prime", [{}, {"prime_actor": True}, {"prime_model": True}, {"model": "true"},
                                   {"critic_options": ONE_FIT_CRITIC}])
def test_compiled_agent_step_gives_the_python_steps_numbers_bit_for_bit(prime):
    """The compiled step and mental trial (lab.learners.ctd.compiled) against the Python step
    they replace, over real and DYNA mental trials, with the learned and the true model, with
    001's learner's critic (replayed λ-returns: 3 real and 3 mental trials fill its memory of
    6) and the one before issue 38 (one fit per trial): the same curves and the same learned
    RFWR states, exactly."""
    (fast_curves, fast), (slow_curves, slow) = _compiled_and_python_runs(prime, trials=3, steps=300)
    for name in fast_curves:
        np.testing.assert_array_equal(fast_curves[name], slow_curves[name])
    assert [t["mean_abs_td"] for t in fast.trials_] == [t["mean_abs_td"] for t in slow.trials_]
    for part in ("critic", "model", "actor") if prime.get("model") != "true" else ("critic", "actor"):
        a, b = getattr(fast, part).rfwr_, getattr(slow, part).rfwr_
        assert a.n_updates_ == b.n_updates_ > 0, part
        np.testing.assert_array_equal(a.fields.rows[: a.n_fields], b.fields.rows[: b.n_fields], err_msg=part)
    assert getattr(fast.model, "speed_seen_", 0) == getattr(slow.model, "speed_seen_", 0)


@pytest.mark.parametrize("parts", [{"critic": "rbf"}, {"critic": "rbf", "model": "true", "control": "value_gradient"}])
def test_compiled_agent_step_with_the_rbf_critic_agrees_with_the_python_step(parts):
    """Doya's RBF critic in the compiled step: its features' exp is libm's and NumPy's dot sums
    in another order, so the two agree to rounding, not bit for bit. Over 2 short trials and a
    mental trial a chaotic learning run has amplified that to ~1e-13 (measured); 1e-9 leaves
    room and still catches any real difference (a wrong sign or index moves these by > 1e-3)."""
    (fast_curves, fast), (slow_curves, slow) = _compiled_and_python_runs(parts, trials=2, steps=120)
    for name in fast_curves:
        np.testing.assert_allclose(fast_curves[name], slow_curves[name], rtol=1e-9, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(fast.critic.w_, slow.critic.w_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast.critic.e_, slow.critic.e_, rtol=1e-9, atol=1e-12)
    assert np.any(fast.critic.w_ != 0)
    a, b = fast.actor.rfwr_, slow.actor.rfwr_
    assert a.n_updates_ == b.n_updates_ > 0
    np.testing.assert_allclose(a.fields.rows[: a.n_fields], b.fields.rows[: b.n_fields], rtol=1e-9, atol=1e-12)


def test_compiled_agent_step_is_used_only_where_it_applies():
    agent = CTDAgent(dt=1 / 60, u_max=5.0)
    assert agent.compiled_step_applies()
    agent.critic.rfwr_.engine = "vectorized"  # a NumPy-engine RFWR takes the Python step
    assert not agent.compiled_step_applies()
    # A fixed model with a constant ∂f/∂u (the pendulum's equations) and the RBF critic are covered ...
    assert CTDAgent(dt=1 / 60, u_max=5.0, model=PendulumDynamics()).compiled_step_applies()
    features = PeriodicRBF()
    assert CTDAgent(dt=1 / 60, u_max=5.0, critic=LinearCritic(features, features.n_features)).compiled_step_applies()
    # ... other models and feature maps are not.
    class TrueModelWithoutConstant(PendulumDynamics):
        constant_jacobian_u = None

    assert not CTDAgent(dt=1 / 60, u_max=5.0, model=TrueModelWithoutConstant()).compiled_step_applies()
    assert not CTDAgent(dt=1 / 60, u_max=5.0, critic=LinearCritic(_quadratic_features, 3)).compiled_step_applies()
    assert not CTDAgent(dt=1 / 60, u_max=5.0, critic=RFWRCritic(target="td")).compiled_step_applies()
    assert not CTDAgent(dt=1 / 60, u_max=5.0, reward_fn=lambda x: -x[0] ** 2).compiled_step_applies()


def test_compiled_agent_step_refuses_parts_of_other_sizes():
    """The kernels index (θ, θ̇), one action and the RBF grid unchecked: parts of other sizes
    take the Python step (which names what is wrong) rather than write out of bounds."""
    features = PeriodicRBF()
    short = LinearCritic(features, features.n_features - 1)
    assert not CTDAgent(dt=1 / 60, u_max=5.0, critic=short).compiled_step_applies()
    assert not CTDAgent(dt=1 / 60, u_max=5.0, critic=RFWRCritic(n_in=3, norm_in=(1, 3, 1))).compiled_step_applies()


def _critic_error_along_the_optimal_policy(reward_sign: float) -> tuple[float, float]:
    """An RFWR critic trained by its own rule on six 10 s trials of V*'s greedy policy (which
    swings up and balances), scored on a seventh: RMSE against V* on that trial's states, and
    V = 0's."""
    from lab.domains.pendulum.optimal_value import GreedyPolicy, optimal_value

    value = optimal_value(n_theta=151, n_omega=151)
    env = lab.make("pendulum", episode_seconds=10.0)
    critic = RFWRCritic()
    for trial in range(6):
        states = rollout(env, GreedyPolicy(value), steps=600, seed=trial).observations
        critic.reset()
        for x0, x1 in zip(states[:-1], states[1:]):
            r = reward_sign * 0.5 * (np.cos(x0[0]) + np.cos(x1[0]))
            critic.update(x0, r, x1, dt=DT, tau=TAU, kappa=KAPPA)
        critic.end_trial()
    states = rollout(env, GreedyPolicy(value), steps=600, seed=99).observations
    truth = value(states)
    learned = np.array([critic.value(x) for x in states])
    return float(np.sqrt(np.mean((learned - truth) ** 2))), float(np.sqrt(np.mean(truth**2)))


def test_the_rfwr_critic_learns_toward_the_true_value_along_the_optimal_policy():
    """Measured: RMSE 0.71 against V = 0's 0.93 after six trials (0.84 after one): the critic
    learns, slowly (issue 19 chooses its settings on this error). A critic fed the reward with
    its sign flipped (a broken critic: it learns -V*) ends at 1.15, farther than V = 0."""
    error, baseline = _critic_error_along_the_optimal_policy(+1.0)
    assert error < 0.85 * baseline, (error, baseline)
    broken, _ = _critic_error_along_the_optimal_policy(-1.0)
    assert broken > baseline, (broken, baseline)
