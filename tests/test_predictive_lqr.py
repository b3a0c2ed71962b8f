"""001's model-based predictive LQR (lab.learners.lqr.predictive): on a known linear cart-pole
axis with delayed measurements it learns the model, and its controller balances; without its
prediction it does not."""

from __future__ import annotations

import numpy as np
import pytest

from lab.data import Trajectory

from lab.learners.lqr.predictive import PredictiveLQR, _augmented, discretise

DT, DELAY, G_OVER_L, L = 1 / 60, 7, 14.715, 2 / 3  # a 1 m rod: l = 2/3 m
PROCESS = 0.001  # rad/s per step: a small unmeasured disturbance of the pole
NOISE = 1e-4  # m and rad: measurement noise (the centred smoothing makes noise in theta an error in the variables)


def _axis():
    A_c = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, G_OVER_L, 0.0]])
    B_c = np.array([[0.0], [1.0], [0.0], [-1.0 / L]])
    return discretise(A_c, B_c, DT)


def _run(learner, steps, *, seed, controller=None):
    """Two decoupled true axes; measurements DELAY steps old with small noise. ``controller``
    (state -> command) drives them instead of the learner, which then only watches."""
    A, B = _axis()
    rng = np.random.default_rng(seed)
    x = np.zeros((2, 4))
    x[:, 2] = (0.02, -0.01)
    history, measured_rows, commands = [], [], []
    wander = np.zeros(2)  # the demonstrator's slow (AR(1)) motor noise: excitation within the smoothing's band
    for k in range(steps):
        history.append(x.copy())
        old = history[max(0, k - DELAY)]
        measured = np.array([old[0, 0], old[0, 2], old[1, 0], old[1, 2]]) + NOISE * rng.standard_normal(4)
        measured_rows.append(measured)
        if controller is None:
            u = learner.act(measured)
        else:
            wander = 0.9 * wander + np.sqrt(1 - 0.9**2) * rng.standard_normal(2)
            u = controller(x) + 0.5 * wander
        u = np.clip(u, -20, 20)
        commands.append(u)
        if controller is None:
            learner.observe(u)
        x = np.array([A @ x[a] + B[:, 0] * u[a] for a in range(2)])
        x[:, 3] += PROCESS * rng.standard_normal(2)
        if np.abs(x[:, 2]).max() > 0.5:
            return k, np.array(measured_rows), np.array(commands)
    return steps, np.array(measured_rows), np.array(commands)


def _demonstrator(x):
    K = np.array([-10.0, -12.0, -120.0, -30.0])  # a stabilising gain for the true, undelayed state
    return -np.array([K @ x[0], K @ x[1]])


def _trajectory(measured, commands) -> Trajectory:
    return Trajectory(t=np.arange(len(measured)) * DT, observations=measured, actions=commands)


def _learner(**kw):
    return PredictiveLQR(n_axes=2, dt=DT, delay=DELAY, Q=np.diag([10.0, 0.0, 50.0, 0.0]), R=0.01,
                         action_limit=20.0, **kw)


@pytest.mark.parametrize("inputs", ["pole", "full"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_learns_the_axis_model_from_a_demonstration(inputs, seed):
    learner = _learner(model_inputs=inputs)
    _, measured, commands = _run(learner, 1800, seed=seed, controller=_demonstrator)
    learner.fit(_trajectory(measured, commands))
    for axis in range(2):
        J = learner.slopes(axis)  # d(x_dd, theta_dd) / d(x, x_dot, theta, theta_dot, u)
        assert J is not None
        # Noise in the smoothed regressors biases the slopes toward zero (errors in the
        # variables), the price of learning from measured positions alone: below the truth, and
        # by at most 25 % (theta) and 7 % (u); seeds 0-3 gave 4-20 % and 1.3-4.5 % low.
        assert 0.75 < J[1, 2] / G_OVER_L < 1.0, J[1, 2] / G_OVER_L  # theta_dd / theta = g / l
        assert 0.93 < J[1, 4] / (-1 / L) < 1.0, J[1, 4] * -L  # theta_dd / u = -1 / l
        assert J[0, 4] == pytest.approx(1.0, rel=0.02)  # x_dd / u = 1: u is observed as x_dd
        assert abs(J[1, 0]) < 0.1 * G_OVER_L  # the pole does not care where the fingertip is


@pytest.mark.parametrize("handling", ["predict", "augment"])
def test_balances_after_the_demonstration_and_not_without_prediction(handling):
    demo = _learner()
    _, measured, commands = _run(demo, 1800, seed=1, controller=_demonstrator)
    for delay_handling, expect_balanced in ((handling, True), ("ignore", False)):
        learner = _learner(delay_handling=delay_handling)
        learner.fit(_trajectory(measured, commands))
        assert learner.gain_ is not None
        steps, _, _ = _run(learner, 1200, seed=2)
        assert (steps == 1200) == expect_balanced, (delay_handling, steps)


def test_explores_until_a_model_is_usable():
    """Without a model the commands are the exploration noise: zero mean, ``exploration_std``
    per axis, independent between the axes; once a demonstration gave a model, they are the
    policy's, and the noise is gone."""
    learner = _learner(exploration_std=1.0)
    assert learner.gain_ is None
    commands = np.array([learner.act(np.zeros(4)) for _ in range(2000)])
    assert commands.shape == (2000, 2)
    assert np.abs(commands.mean(axis=0)).max() < 0.1 and np.abs(commands.std(axis=0) - 1.0).max() < 0.06
    assert abs(np.corrcoef(commands.T)[0, 1]) < 0.1
    _, measured, demo_commands = _run(_learner(), 1800, seed=1, controller=_demonstrator)
    learner.fit(_trajectory(measured, demo_commands))
    assert learner.gain_ is not None
    learner.reset()
    assert np.all(learner.act(np.zeros(4)) == 0)  # at the origin the policy commands nothing


def test_augmented_model_delays_the_command_by_the_delay():
    A, B = _axis()
    A_z, B_z, _ = _augmented(A, B, np.eye(4), 3)
    z = np.zeros(4 + 3)
    z = A_z @ z + B_z[:, 0] * 1.0  # a command enters the register ...
    for _ in range(2):
        assert np.all(z[:4] == 0)
        z = A_z @ z
    z = A_z @ z  # ... and reaches the state after 3 steps
    assert np.allclose(z[:4], B[:, 0])


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="command_source"):
        _learner(command_source="guessed")
    with pytest.raises(ValueError, match="delay_handling"):
        _learner(delay_handling="wish")
    with pytest.raises(ValueError, match="model_inputs"):
        _learner(model_inputs="everything")
    with pytest.raises(ValueError, match="window"):
        _learner(window=4)
