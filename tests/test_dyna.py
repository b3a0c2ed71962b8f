"""Trial-by-trial swing-up learning, DYNA's mental trials and priming from the teacher."""

from __future__ import annotations

import numpy as np
import pytest

import lab
import lab.harness  # installs lab_experiments, the experiment helpers' package
from lab.data import Demonstrations, Trajectory
from lab.domains.pendulum.constants import MAX_TORQUE
from lab.domains.pendulum.dynamics import PendulumDynamics
from lab.learners.ctd.agent import CTDAgent
from lab.learners.ctd.critics import LinearCritic, RFWRCritic
from lab.learners.ctd.dyna import learning_run, mental_trial
from lab.learners.ctd.models import RFWRModel
from lab_experiments._swingup import (
    DT,
    mental_start,
    swingup_agent,
    teacher_demonstrations,
    time_up,
    trial_measures,
    trials_to_reach,
)

PENDULUM = {"dt": DT, "u_max": MAX_TORQUE}  # what CTDAgent must be told of the pendulum


def test_time_up_counts_the_upper_half_after_wrapping():
    theta = np.array([0.0, 1.5, 1.6, np.pi, -1.5, 2 * np.pi + 0.1, -2 * np.pi - 1.6])
    assert time_up(theta, 0.5) == pytest.approx(4 * 0.5)


def test_trials_to_reach_needs_a_window_that_stays_above():
    assert trials_to_reach([50, 0, 0, 46, 47, 44], 45.0) == 4.0  # one lucky first trial does not count
    assert trials_to_reach([50, 0, 0, 46, 47, 44], 45.0, window=1) == 1.0
    assert trials_to_reach([50, 50], 45.0) == np.inf  # no complete window: censored
    assert trials_to_reach([10, 20, 30], 45.0) == np.inf
    with pytest.raises(ValueError):
        trials_to_reach([1.0], 0.0, window=0)


def _trained_agent():
    env = lab.make("pendulum", max_episode_steps=600)
    agent = CTDAgent(**PENDULUM, critic=RFWRCritic(), control="actor", seed=0)
    learning_run(env, agent, trials=2, steps=600, seed=0)
    return agent


def test_a_mental_trial_teaches_critic_and_actor_but_not_the_model():
    agent = _trained_agent()
    grid = np.column_stack([np.linspace(-np.pi, np.pi, 30), np.linspace(-6, 6, 30), np.linspace(-5, 5, 30)])
    model_before = agent.model.rfwr_.predict(grid)
    fields_before = agent.model.rfwr_.n_fields
    th, om = np.meshgrid(np.linspace(-np.pi, np.pi, 20), np.linspace(-6, 6, 20))
    probe = np.column_stack([th.ravel(), om.ravel()])
    values_before = [agent.critic.value(x) for x in probe]
    actor_before = [agent.actor.predict(x) for x in probe]
    states, actions = mental_trial(agent, 600, np.random.default_rng(0))
    assert states.shape == (601, 2) and actions.shape == (600, 1) and np.all(np.isfinite(states))
    assert np.all(np.abs(states[:, 0]) <= np.pi)
    assert np.max(np.abs(states[:, 1])) <= agent.model.speed_seen_ + 1e-12
    np.testing.assert_array_equal(agent.model.rfwr_.predict(grid), model_before)
    assert agent.model.rfwr_.n_fields == fields_before
    assert agent.learn_model  # restored
    assert [t["mental"] for t in agent.trials_] == [0.0, 0.0, 1.0]
    changed_v = np.mean([agent.critic.value(x) != v for x, v in zip(probe, values_before)])
    changed_a = np.mean([agent.actor.predict(x) != a for x, a in zip(probe, actor_before)])
    assert changed_v > 0.1 and changed_a > 0.02, (changed_v, changed_a)


def test_a_mental_trial_in_the_true_model_is_an_euler_integration_of_the_pendulum():
    agent = CTDAgent(**PENDULUM, critic=RFWRCritic(), model=PendulumDynamics(), control="actor", noise_sigma=0.3,
                     seed=0)
    states, actions = mental_trial(agent, 120, np.random.default_rng(0), start_angle=2.0, start_spread=0.0)
    assert np.std(actions) > 0.1  # the exploration noise moves the torque
    f = PendulumDynamics()
    x = np.array([2.0, 0.0])
    for k in range(120):
        x = x + agent.dt * f.predict(x, actions[k])
        x[0] = (x[0] + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(states[k + 1], x, atol=1e-9)


def test_mental_trial_validates_its_arguments():
    agent = CTDAgent(**PENDULUM, model=PendulumDynamics(), seed=0)
    with pytest.raises(ValueError, match="steps"):
        mental_trial(agent, 0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="omega_max"):
        mental_trial(agent, 10, np.random.default_rng(0), omega_max=np.inf)


def test_swingup_agent_swaps_components_and_refuses_unknown_ones():
    default = swingup_agent(seed=0)
    assert isinstance(default.critic, RFWRCritic) and isinstance(default.model, RFWRModel)
    assert default.control == "actor"
    # 001's learner's critic replays λ-returns (issue 38); critic_options override it, setting by setting
    assert (default.critic.replay_trials, default.critic.replay_passes) == (6, 3)
    before = swingup_agent(seed=0, critic_options={"replay_trials": 1, "replay_passes": 1, "init_D": 5.0})
    assert (before.critic.replay_trials, before.critic.replay_passes) == (1, 1)
    assert swingup_agent(seed=0, critic_options={"init_D": 5.0}).critic.replay_passes == 3
    doya = swingup_agent(seed=0, critic="rbf", model="true", control="value_gradient")
    assert isinstance(doya.critic, LinearCritic) and isinstance(doya.model, PendulumDynamics)
    assert doya.control == "value_gradient"
    with pytest.raises(ValueError, match="critic must be"):
        swingup_agent(seed=0, critic="table")
    with pytest.raises(ValueError, match="model must be"):
        swingup_agent(seed=0, model="table")
    with pytest.raises(ValueError, match="prime_model needs the learned model"):
        swingup_agent(seed=0, prime_model=True, model="true")


def test_primed_actor_knows_right_away_how_to_swing_up_and_scratch_does_not():
    """001 §2.1.1: 'The system knew right away how to pump up the pendulum'. The first 60 s trial
    of ten runs each (seeds 0-9, as the full-scale swingup-ctd runs; a trial costs ~0.2 s after
    the teacher's demonstrations are made once): measured, the primed actor swings up (T_up >
    45 s) in 6 of 10, scratch in 0 of 10; median T_up 56.9 s against 13.8 s. One seed alone
    would decide nothing: the primed actor fails its first trial in 4 of the 10."""
    env = lab.make("pendulum", max_episode_steps=3600)
    first = {primed: np.array([learning_run(env, swingup_agent(seed=seed, prime_actor=primed), trials=1, steps=3600,
                                            trial_measures=trial_measures(env), seed=seed)["time_up"][0]
                               for seed in range(10)])
             for primed in (False, True)}
    swung_up = {primed: int(np.sum(t > 45.0)) for primed, t in first.items()}
    assert swung_up[True] >= 4 and swung_up[False] <= 1, first
    assert np.median(first[True]) > 2 * np.median(first[False]), first


def test_primed_model_predicts_the_pendulum_on_the_demonstrated_states():
    demos = teacher_demonstrations()
    agent = swingup_agent(seed=0, prime_model=True)
    truth = PendulumDynamics()
    errors, spread = [], []
    for traj in demos.trajectories:
        for x, u in zip(traj.observations[::7], traj.actions[::7]):
            errors.append(agent.model.predict(x, u)[1] - truth.predict(x, u)[1])
            spread.append(truth.predict(x, u)[1])
    rmse, scale = float(np.sqrt(np.mean(np.square(errors)))), float(np.std(spread))
    assert rmse < 0.25 * scale, (rmse, scale)
    # the control gain d(theta_ddot)/du is 1/(m l^2) = 1 in truth
    gains = [agent.model.jacobian_u(x, u)[1, 0] for x, u in zip(demos.trajectories[0].observations[:300:10],
                                                                  demos.trajectories[0].actions[:300:10])]
    assert np.median(gains) == pytest.approx(1.0, abs=0.3)


def test_priming_refuses_demonstrations_of_the_wrong_shape():
    traj = Trajectory(t=np.arange(5) / 60, observations=np.zeros((5, 1)), actions=np.zeros((5, 1)),
                      states=np.zeros((5, 1)), name="bad-one")
    demos = Demonstrations(trajectories=(traj,), observation_names=("theta",), action_names=("tau",),
                           state_names=("theta",), units={}, rate_hz=60.0)
    with pytest.raises(ValueError, match="bad-one"):
        CTDAgent(**PENDULUM, seed=0).fit(demos, model=False)


def test_learning_run_is_deterministic_and_seeded():
    env = lab.make("pendulum", max_episode_steps=300)
    runs = [learning_run(env, swingup_agent(seed=s), trials=2, steps=300, mental_trials=1,
                         mental_start=mental_start(env), trial_measures=trial_measures(env), seed=s)
            for s in (3, 3, 4)]
    assert list(runs[0]) == ["time_up", "mean_reward", "mean_abs_td"]  # the trial measures first
    for name in ("time_up", "mean_abs_td", "mean_reward"):
        np.testing.assert_array_equal(runs[0][name], runs[1][name])
    assert not np.array_equal(runs[0]["mean_abs_td"], runs[2]["mean_abs_td"])


def test_learning_run_needs_the_mental_start_and_keeps_the_agents_measures():
    agent = CTDAgent(**PENDULUM, seed=0)
    with pytest.raises(ValueError, match="mental_start"):
        learning_run(None, agent, trials=1, steps=10, mental_trials=1)
    with pytest.raises(ValueError, match="clash"):
        learning_run(None, agent, trials=1, steps=10, trial_measures={"mean_reward": len})


def test_one_fit_conditions_name_the_critic_before_issue_38_and_keep_each_conditions_options():
    from lab.harness import Condition
    from lab_experiments._swingup import ONE_FIT_CRITIC, one_fit_conditions

    memory = Condition("critic_memory", {"agent": {"critic_options": {"lambda_init": 0.99}, "c": 0.5}, "x": 1})
    (twin,) = one_fit_conditions((memory,))
    assert twin.name == "critic_memory_one_fit" and twin.params["x"] == 1
    assert twin.params["agent"] == {"critic_options": {"lambda_init": 0.99, **ONE_FIT_CRITIC}, "c": 0.5}
    assert memory.params["agent"]["critic_options"] == {"lambda_init": 0.99}  # the original is untouched
