"""DAgger and closed-loop evaluation (lab.learners.policy_id: dagger, evaluation).

The pendulum balance task with a privileged expert: the LQR expert acts on the true state,
the learner sees the sensors 50 ms late (observation delay) plus its previous action. From
the demonstrations alone a kernel policy falls off the narrow region the expert visits and
cannot recover (it reverts to the mean action far from its data); DAgger's expert labels on
the states the learner itself visits teach it to.
"""

from __future__ import annotations

import numpy as np
import pytest

import lab
from lab.domains.pendulum.experts import balance_expert as pendulum_balance_expert
from lab.learners.policy_id.dagger import BetaSchedule, DAgger
from lab.learners.policy_id.evaluation import Supervised, closed_loop_score
from lab.learners.policy_id.n4sid import N4SIDPolicy
from lab.learners.policy_id.reactive import KernelPolicy, RidgePolicy
from lab.policy import Policy
from lab.rollout import rollout

STEPS = 300  # 5 s at 60 Hz


def pendulum(delay: float = 0.05):
    return lab.make("pendulum", initial_angle=0.0, initial_angle_spread=0.3, observation_delay=delay,
                    actuator_noise_std=0.1, sensor_noise_std={"angle": 0.002, "angular_velocity": 0.01})


@pytest.fixture(scope="module")
def setting():
    env = pendulum()
    # The LQR balance expert (lab.experts), linearised on an env without sensor delays
    # (MuJoCo cannot differentiate through them); the physics and so the gain are the same.
    expert = pendulum_balance_expert(lab.make("pendulum"))
    demos = [rollout(env, _Privileged(expert, env), steps=STEPS, seed=s) for s in range(3)]
    return env, expert, demos


class _Privileged(Policy):
    """The expert in control, acting on the true state."""

    def __init__(self, expert, env):
        self.expert, self.env = expert, env

    def reset(self):
        self.expert.reset()

    def act(self, observation):
        return self.expert.act(self.env.unwrapped.state())

    def observe(self, action):
        self.expert.observe(action)


def test_dagger_improves_a_policy_that_cannot_imitate_from_demonstrations_alone(setting):
    env, expert, demos = setting
    dagger = DAgger(KernelPolicy(alpha=1e-2), expert, env, iterations=4, steps=STEPS, rollouts=2,
                    expert_sees="state", seed=0).fit(demos)
    errors, returns = dagger.errors_, dagger.returns_
    assert len(errors) == 5 and len(returns) == 5
    # Round 0 (demonstrations only) drops the pendulum; the last round balances like the expert.
    assert returns[0] < 0.6 * STEPS, returns  # reward cos(theta) per step: 300 is upright throughout
    assert returns[-1] > 0.99 * STEPS, returns
    assert errors[-1] < 0.25 * errors[0], errors
    assert dagger.history_[-1]["samples"] == 3 * STEPS + 4 * 2 * STEPS
    assert len(dagger.trajectories_) == len(dagger.targets_) == 3 + 4 * 2
    # Each round's policy is kept; the last is the final one, the first knows only the demos.
    assert len(dagger.policies_) == 5 and dagger.policies_[-1] is dagger.policy_
    first = KernelPolicy(alpha=1e-2).fit(demos)
    np.testing.assert_array_equal(dagger.policies_[0].predict_actions(demos[0]), first.predict_actions(demos[0]))


def test_aggregated_data_keep_the_executed_actions_and_label_them(setting):
    env, expert, demos = setting
    dagger = DAgger(RidgePolicy(), expert, env, iterations=1, steps=50, expert_sees="state", seed=1).fit(demos)
    new, labels = dagger.trajectories_[-1], dagger.targets_[-1]
    np.testing.assert_array_equal(dagger.targets_[0], demos[0].actions)  # demonstrations: own actions
    # The rollout's actions are what was executed (the learner's command plus actuator noise),
    # its targets what the privileged expert would have commanded in those states.
    commanded = np.clip(-expert.K @ new.states.T, -5, 5).T
    np.testing.assert_allclose(labels, commanded, atol=1e-9)
    assert not np.allclose(new.actions, labels)


class _Recording(N4SIDPolicy):
    """An N4SID policy that logs how DAgger drives its filter."""

    log: list = []

    def _reset(self):
        super()._reset()
        _Recording.log.append(("reset",))

    def _act(self, observation):
        _Recording.log.append(("act",))
        return super()._act(observation)

    def _observe(self, action):
        _Recording.log.append(("observe", np.array(action)))
        super()._observe(action)


def test_dynamic_policies_are_reset_and_stepped_along_each_rollout(setting):
    env, expert, demos = setting
    _Recording.log = []
    dagger = DAgger(_Recording(order=2, horizon=5), expert, env, iterations=1, steps=40, rollouts=2,
                    expert_sees="state", seed=2).fit(demos)
    log = _Recording.log
    # After the last fit: per rollout one reset, then act/observe alternating, each observe
    # receiving the action the env executed.
    last = dagger.trajectories_  # round 1's rollouts are not aggregated; round 0's are
    rollout_logs, current = [], None
    for entry in log:
        if entry[0] == "reset":
            current = []
            rollout_logs.append(current)
        elif current is not None:
            current.append(entry)
    stepped = [r for r in rollout_logs if r]
    assert len(stepped) == 4  # 2 rounds x 2 rollouts
    for steps in stepped:
        assert [e[0] for e in steps] == ["act", "observe"] * 40
    executed = [e[1] for e in stepped[0] if e[0] == "observe"]
    np.testing.assert_allclose(np.array(executed), last[3].actions)  # round 0, rollout 0


def test_beta_schedule_and_argument_errors(setting):
    env, expert, demos = setting
    assert BetaSchedule.of(0.5, 4).values == (0.5, 0.25, 0.125, 0.0625)
    assert BetaSchedule.of(0.0, 3).values == (0.0, 0.0, 0.0)  # pure DAgger
    with pytest.raises(ValueError, match=r"beta values must be in \[0, 1\]"):
        BetaSchedule((0.5, 1.5))
    # beta = 1 in round 1: the expert acts in every step of its (aggregated) rollout, so the
    # executed actions are its labels plus the actuator noise (std 0.1).
    dagger = DAgger(RidgePolicy(), expert, env, iterations=2, steps=30, beta=[0.0, 1.0, 0.0], expert_sees="state",
                    seed=3).fit(demos)
    assert dagger.history_[1]["beta"] == 1.0
    assert np.max(np.abs(dagger.trajectories_[-1].actions - dagger.targets_[-1])) < 0.5
    assert np.max(np.abs(dagger.trajectories_[-2].actions - dagger.targets_[-2])) > 0.5  # round 0: the learner
    with pytest.raises(ValueError, match="beta has 2 values; expected 4"):
        DAgger(RidgePolicy(), expert, env, iterations=3, beta=[0.0, 1.0]).fit(demos)
    with pytest.raises(ValueError, match="iterations must be"):
        DAgger(RidgePolicy(), expert, env, iterations=-1).fit(demos)
    with pytest.raises(ValueError, match="expert_sees must be"):
        Supervised(RidgePolicy(), expert, env, expert_sees="pixels")


def test_dagger_over_seeds_usually_ends_balancing_and_always_passes_through_a_balancing_round(setting):
    """Seed 0 above is one of eight: over DAgger seeds 0-7 (its rollouts' starts), the
    demonstrations alone balance in at most one run, the last round balances in at least 6 of
    8, and some round balances in at least 7 (measured: 0 of 8, 6 of 8 and 7 of 8; balancing is
    a return above 0.99 of the steps). DAgger is not monotone: its guarantee is for a policy
    among the rounds. Seed 1's demonstration-only policy nearly balanced (291 of 300) and the
    aggregated rounds lost it; seed 4 balanced in round 2 and fell back to 190."""
    env, expert, demos = setting
    runs = [DAgger(KernelPolicy(alpha=1e-2), expert, env, iterations=4, steps=STEPS, rollouts=2, expert_sees="state",
                   seed=seed).fit(demos).returns_ for seed in range(8)]
    balanced = np.array(runs) > 0.99 * STEPS
    assert balanced[:, 0].sum() <= 1 and balanced[:, -1].sum() >= 6 and balanced.any(axis=1).sum() >= 7, runs


def test_closed_loop_score_of_the_expert_and_of_a_learned_policy(setting):
    env, expert, demos = setting
    perfect = closed_loop_score(env, _Privileged(expert, env), expert, steps=60, seeds=[0, 1], expert_sees="state")
    assert perfect.rmse == 0.0 and perfect.returns == perfect.expert_returns
    learned = RidgePolicy().fit(demos)
    score = closed_loop_score(env, learned, expert, steps=60, seeds=[0, 1], expert_sees="state")
    assert len(score.returns) == 2 and score.steps == (60, 60)
    # A learned policy scores above the expert itself (0) and well below commanding nothing,
    # whose error would be the labels' own RMS (measured: 0.17 against 0.60).
    labels = np.concatenate(score.labels)
    assert 0.0 < score.rmse < 0.5 * float(np.sqrt(np.mean(labels ** 2)))
    assert len(score.labels[0]) == score.trajectories[0].T


def test_rollouts_too_short_for_the_learner_are_measured_but_not_aggregated(setting):
    env, expert, demos = setting
    learner = N4SIDPolicy(order=2, horizon=5)
    steps = learner.min_samples() - 1  # every rollout one sample short of what a fit accepts
    dagger = DAgger(learner, expert, env, iterations=2, steps=steps, rollouts=2, expert_sees="state", seed=0).fit(demos)
    assert [h["dropped"] for h in dagger.history_] == [2, 2, 2]
    assert [h["steps"] for h in dagger.history_] == [[steps, steps]] * 3  # measured all the same
    assert len(dagger.trajectories_) == len(demos) and np.isfinite(dagger.errors_).all()
