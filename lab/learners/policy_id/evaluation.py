"""Evaluating policies the way 000 does, and in closed loop.

- ``expected_action_rmse``: held-out one-step error of the expected action. The policy
  filters each test trajectory with teacher forcing (``predict_actions``: reactive policies
  see the previous action and the current observation, dynamic ones the whole history) and
  its expected actions are compared with the demonstrator's.
- ``free_run_rmse``: the same with the policy conditioned on its own expected actions instead
  of the recorded ones (as in closed loop, without the environment's response).
- ``normalised_rmse``: the same divided by the error of ``MeanPolicy`` fitted on the training
  data (000's "Mean" baseline; below 1 means better than predicting the average action).
- ``compare_learners``: fit several learners on one training set, score them on one test set.
- ``closed_loop_score``: run a policy in an environment while the expert labels every state
  the policy visits; the score is the RMSE between the policy's commands and the expert's
  labels along the policy's own trajectories, with the environment's return beside the
  expert's own return from the same seeds.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from lab.data import Trajectory
from lab.learners.policy_id.policies import PolicyLearner, as_sequences
from lab.learners.policy_id.reactive import MeanPolicy
from lab.policy import Policy
from lab.rollout import rollout

__all__ = [
    "ClosedLoopScore",
    "Supervised",
    "closed_loop_score",
    "compare_learners",
    "expected_action_rmse",
    "free_run_rmse",
    "normalised_rmse",
]


def expected_action_rmse(policy: PolicyLearner, demos: Any, *, per_channel: bool = False) -> float | np.ndarray:
    """Root-mean-square error of ``policy.predict_actions`` against the recorded actions,
    pooled over every sample of ``demos`` (and over action channels unless ``per_channel``)."""
    errors = []
    for seq in as_sequences(demos):
        predicted = policy.predict_actions(seq)
        errors.append(predicted - seq.actions)
    err = np.concatenate(errors, axis=0)
    per = np.sqrt(np.mean(err**2, axis=0))
    return per if per_channel else float(np.sqrt(np.mean(err**2)))


def free_run_rmse(policy: PolicyLearner, demos: Any) -> float:
    """RMSE against the recorded actions of ``policy`` conditioned on its own outputs (its
    expected action executed, as in closed loop) instead of the recorded actions (teacher
    forcing: ``expected_action_rmse``), pooled over every sample of ``demos``. A policy that
    predicts well only by copying the previous recorded action scores well there and badly
    here; a dynamic policy whose filter diverges without its innovations scores infinite or NaN."""
    errors = []
    for seq in as_sequences(demos):
        policy.reset()
        for observation, action in zip(seq.observations, seq.actions):
            expected = np.asarray(policy.act(observation), dtype=np.float64)
            policy.observe(expected)
            errors.append(expected - action)
    return float(np.sqrt(np.mean(np.square(errors))))


def normalised_rmse(policy: PolicyLearner, train: Any, test: Any) -> float:
    """``expected_action_rmse`` on ``test`` divided by that of the training mean action."""
    baseline = expected_action_rmse(MeanPolicy().fit(train), test)
    return expected_action_rmse(policy, test) / baseline if baseline > 0 else float("inf")


def compare_learners(learners: Mapping[str, PolicyLearner], train: Any, test: Any) -> dict[str, dict[str, float]]:
    """Fit each learner on ``train`` and score it on ``test``.

    Returns per name ``rmse``, ``normalised_rmse`` (by the mean baseline) and ``fit_seconds``.
    """
    baseline = expected_action_rmse(MeanPolicy().fit(train), test)
    out: dict[str, dict[str, float]] = {}
    for name, learner in learners.items():
        start = time.perf_counter()
        learner.fit(train)
        fit_seconds = time.perf_counter() - start
        rmse = expected_action_rmse(learner, test)
        out[name] = {"rmse": rmse, "normalised_rmse": rmse / baseline if baseline > 0 else float("inf"),
                     "fit_seconds": fit_seconds}
    return out


ExpertInput = str | Callable[[gym.Env, np.ndarray], np.ndarray]


def _expert_view(env: gym.Env, observation: np.ndarray, expert_sees: ExpertInput) -> np.ndarray:
    if callable(expert_sees):
        return np.asarray(expert_sees(env, observation), dtype=np.float64)
    if expert_sees == "state":
        return np.asarray(env.unwrapped.state(), dtype=np.float64)
    return observation


class Supervised(Policy):
    """Runs ``policy`` while ``expert`` labels every step (both are stepped along the rollout).

    ``act`` returns the policy's command, or with probability ``beta`` (drawn from ``rng``)
    the expert's; both are then conditioned on the executed action. ``labels`` and
    ``commands`` record the expert's and the policy's actions per step. ``expert_sees`` is
    "observation", "state" (``env.unwrapped.state()``: an expert with privileged
    information) or a function ``(env, observation) -> expert input``.
    """

    def __init__(self, policy: Policy, expert: Policy, env: gym.Env, *, beta: float = 0.0,
                 rng: np.random.Generator | None = None, expert_sees: ExpertInput = "observation") -> None:
        if not 0.0 <= beta <= 1.0:
            raise ValueError(f"beta must be in [0, 1], got {beta}")
        if not (callable(expert_sees) or expert_sees in ("observation", "state")):
            raise ValueError(f'expert_sees must be "observation", "state" or a function, got {expert_sees!r}')
        self.policy, self.expert, self.env = policy, expert, env
        self.beta, self.rng, self.expert_sees = float(beta), rng, expert_sees
        self.labels: list[np.ndarray] = []
        self.commands: list[np.ndarray] = []

    def reset(self) -> None:
        self.policy.reset()
        self.expert.reset()
        self.labels, self.commands = [], []

    def act(self, observation: np.ndarray) -> np.ndarray:
        label = np.asarray(self.expert.act(_expert_view(self.env, observation, self.expert_sees)), dtype=np.float64)
        command = np.asarray(self.policy.act(observation), dtype=np.float64)
        self.labels.append(label.reshape(-1))
        self.commands.append(command.reshape(-1))
        use_expert = self.beta > 0 and (self.beta >= 1 or (self.rng is not None and self.rng.random() < self.beta))
        return label if use_expert else command

    def observe(self, action: np.ndarray) -> None:
        self.policy.observe(action)
        self.expert.observe(action)


@dataclass(frozen=True)
class ClosedLoopScore:
    """Closed-loop evaluation of a policy against an expert over several seeds.

    ``rmse``: the policy's commands vs the expert's labels, pooled over every visited step;
    ``returns`` / ``expert_returns``: the env's return per seed for the policy / the expert;
    ``steps``: steps survived per seed; ``terminated``: episodes that ended in failure.
    """

    rmse: float
    returns: tuple[float, ...]
    expert_returns: tuple[float, ...]
    steps: tuple[int, ...]
    terminated: int
    trajectories: tuple[Trajectory, ...] = field(repr=False)
    labels: tuple[np.ndarray, ...] = field(repr=False)


def closed_loop_score(env: gym.Env, policy: Policy, expert: Policy, *, steps: int, seeds: Sequence[int],
                      expert_sees: ExpertInput = "observation", with_expert_returns: bool = True,
                      options: dict[str, Any] | None = None) -> ClosedLoopScore:
    """Roll ``policy`` out in ``env`` for each seed while ``expert`` labels what it visits.

    ``expert_returns`` come from the expert controlling the env itself on the same seeds
    (skipped, empty, with ``with_expert_returns=False``). ``options`` go to every ``reset``
    (e.g. ``{"state": s}``: every rollout from the same start).
    """
    if not len(seeds):
        raise ValueError("seeds is empty; give at least one seed")
    trajectories, labels, errors = [], [], []
    for seed in seeds:
        supervised = Supervised(policy, expert, env, expert_sees=expert_sees)
        traj = rollout(env, supervised, steps=steps, seed=int(seed), options=options)
        commands, lab = np.asarray(supervised.commands), np.asarray(supervised.labels)
        trajectories.append(traj)
        labels.append(lab)
        errors.append(commands - lab)
    expert_returns: list[float] = []
    if with_expert_returns:
        for seed in seeds:
            own = rollout(env, _ExpertOnly(expert, env, expert_sees), steps=steps, seed=int(seed), options=options)
            expert_returns.append(float(own.info["return"]))
    err = np.concatenate(errors, axis=0)
    return ClosedLoopScore(
        rmse=float(np.sqrt(np.mean(err**2))),
        returns=tuple(float(t.info["return"]) for t in trajectories),
        expert_returns=tuple(expert_returns),
        steps=tuple(int(t.T) for t in trajectories),
        terminated=int(sum(bool(t.info["terminated"]) for t in trajectories)),
        trajectories=tuple(trajectories),
        labels=tuple(labels),
    )


class _ExpertOnly(Policy):
    """The expert in control, fed what it sees (the observation or the privileged state)."""

    def __init__(self, expert: Policy, env: gym.Env, expert_sees: ExpertInput) -> None:
        self.expert, self.env, self.expert_sees = expert, env, expert_sees

    def reset(self) -> None:
        self.expert.reset()

    def act(self, observation: np.ndarray) -> np.ndarray:
        return self.expert.act(_expert_view(self.env, observation, self.expert_sees))

    def observe(self, action: np.ndarray) -> None:
        self.expert.observe(action)
