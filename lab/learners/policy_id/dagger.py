"""DAgger — dataset aggregation (Ross, Gordon & Bagnell 2011) for reactive and dynamic policies.

Round 0 fits the learner on the demonstrations. Each round then rolls the current policy
out in the environment (mixed with the expert with probability ``beta_i``), lets the expert
label every state the rollout visits, adds the relabelled trajectories to the data and
refits a fresh copy of the learner on everything. A dynamic policy is a filter: it is reset
at the start of each rollout and stepped along it (``act`` on each observation, ``observe``
the executed action), and so is a dynamic expert. The closed-loop error of round ``i`` is the
RMSE between the round-``i`` policy's commands and the expert's labels along that policy's
own rollouts (with ``beta_i > 0`` extra rollouts of the pure policy measure it).

The aggregated data keep what the policy saw and did (observations and *executed* actions,
which a reactive policy's previous-action input and a dynamic policy's filter condition on)
and add the expert's labels as the *targets* to predict (``fit(data, targets)``). Replacing
the executed actions by the labels instead teaches a policy that conditions on past actions
to copy the expert's previous action (a smooth, privileged signal it never sees when it acts
alone): the copycat failure (Wen et al. 2020), which we saw make DAgger worse each round.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from lab.data import Trajectory
from lab.learners.policy_id.evaluation import ExpertInput, Supervised
from lab.learners.policy_id.policies import PolicyLearner, as_sequences, check_positive
from lab.policy import Policy
from lab.rollout import rollout

__all__ = ["DAgger"]


@dataclass(frozen=True)
class BetaSchedule:
    """DAgger's mixing: the probability ``values[r]`` that the expert's action is executed in
    round ``r``'s rollouts, one value per round 0..iterations."""

    values: tuple[float, ...]

    def __post_init__(self) -> None:
        for v in self.values:
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"beta values must be in [0, 1], got {list(self.values)}")

    @classmethod
    def ross(cls, p: float, rounds: int) -> BetaSchedule:
        """Ross et al.'s ``beta_r = p ** (r + 1)`` (the demonstrations play their ``beta_1 = 1``);
        ``p = 0`` is pure DAgger."""
        return cls(tuple(p ** (r + 1) for r in range(rounds)) if p > 0 else (0.0,) * rounds)

    @classmethod
    def of(cls, beta: float | Sequence[float] | BetaSchedule, rounds: int) -> BetaSchedule:
        """A schedule from DAgger's ``beta`` argument: a schedule, a number ``p`` (``ross``) or
        one value per round."""
        if isinstance(beta, BetaSchedule):
            schedule = beta
        elif isinstance(beta, (int, float, np.integer, np.floating)):
            schedule = cls.ross(float(beta), rounds)
        else:
            schedule = cls(tuple(float(v) for v in beta))
        if len(schedule.values) != rounds:
            raise ValueError(f"beta has {len(schedule.values)} values; expected {rounds} (one per round 0..iterations)")
        return schedule

    def __getitem__(self, round_: int) -> float:
        return self.values[round_]


class DAgger:
    """Iterative data aggregation around any ``PolicyLearner``.

    Args:
        learner: the learner (unfitted; each round fits a fresh ``learner.clone()``).
        expert: the labelling policy (a domain's expert or any ``Policy``).
        env: the environment the rollouts run in.
        iterations: aggregation rounds after the initial fit (so ``iterations + 1`` policies).
        steps: control steps per rollout (a rollout also stops when the episode ends).
        rollouts: rollouts per round.
        beta: probability that the expert's action is executed in a round's rollouts: a number
            ``p`` for Ross et al.'s schedule ``beta_r = p ** (r + 1)`` (the demonstrations
            play their ``beta_1 = 1``), a sequence with one value per round 0..iterations, or a ``BetaSchedule``.
            The default 0 runs the learner alone.
        expert_sees: "observation", "state" (privileged true state) or a function.
        seed: seeds the rollout seeds and the beta draws.

    After ``fit(demos)``: ``policy_`` (the final fitted learner), ``policies_`` (the fitted
    learner of each round 0..iterations, ``policies_[-1] is policy_``), ``errors_`` (closed-loop RMSE
    per round, round 0 = demonstrations only), ``returns_`` (mean env return per round),
    ``history_`` (one dict per round; ``dropped``: its rollouts too short to fit on, measured
    but not aggregated), ``trajectories_`` (the aggregated trajectories, with
    the executed actions) and ``targets_`` (their expert labels; the demonstrations' own
    actions for the demonstrations).
    """

    def __init__(self, learner: PolicyLearner, expert: Policy, env: gym.Env, *, iterations: int = 5,
                 steps: int = 600, rollouts: int = 1, beta: float | Sequence[float] = 0.0,
                 expert_sees: ExpertInput = "observation", seed: int = 0) -> None:
        self.learner = learner
        self.expert = expert
        self.env = env
        self.iterations = iterations
        self.steps = steps
        self.rollouts = rollouts
        self.beta = beta
        self.expert_sees = expert_sees
        self.seed = seed

    def _rollout(self, policy: PolicyLearner, rng: np.random.Generator, beta: float | None = None):
        """One rollout of ``policy`` with the expert labelling every state (and, with ``beta``,
        its action executed with that probability, drawn from ``rng``); the trajectory and the
        labelling wrapper."""
        mixing = {} if beta is None else {"beta": beta, "rng": rng}
        supervised = Supervised(policy, self.expert, self.env, expert_sees=self.expert_sees, **mixing)
        traj = rollout(self.env, supervised, steps=int(self.steps), seed=int(rng.integers(2**31)))
        return traj, supervised

    def fit(self, demos: Any) -> DAgger:
        """Run the rounds from ``demos`` (``Demonstrations`` or trajectories); returns self."""
        if not isinstance(self.learner, PolicyLearner):
            raise ValueError(f"learner must be a PolicyLearner, got {type(self.learner).__name__}")
        check_positive(self.iterations, "iterations", integer=True, allow_zero=True)
        check_positive(self.steps, "steps", integer=True)
        check_positive(self.rollouts, "rollouts", integer=True)
        betas = BetaSchedule.of(self.beta, int(self.iterations) + 1)
        as_sequences(demos)  # validate early, with the usual messages
        data: list[Any] = list(demos.trajectories) if hasattr(demos, "trajectories") else (
            [demos] if hasattr(demos, "observations") else list(demos))
        targets: list[np.ndarray] = [np.asarray(t.actions, dtype=np.float64) for t in data]
        rng = np.random.default_rng(self.seed)
        self.history_: list[dict[str, Any]] = []
        policy: PolicyLearner | None = None
        self.policies_: list[PolicyLearner] = []
        for round_ in range(int(self.iterations) + 1):
            policy = self.learner.clone().fit(data, targets=targets)
            self.policies_.append(policy)
            beta = betas[round_]
            collected, errors, returns, failures = [], [], [], 0
            measured = []  # the pure policy's rollouts: the round's closed-loop measures
            for r in range(int(self.rollouts)):
                traj, supervised = self._rollout(policy, rng, beta=beta)
                collected.append((traj, np.asarray(supervised.labels)))
                if beta == 0.0:
                    measured.append((traj, supervised))
            if beta > 0.0:  # measure the pure policy separately
                measured = [self._rollout(policy, rng) for _ in range(int(self.rollouts))]
            for traj, supervised in measured:
                errors.append(np.asarray(supervised.commands) - np.asarray(supervised.labels))
                returns.append(float(traj.info["return"]))
                failures += bool(traj.info["terminated"])
            err = np.concatenate(errors, axis=0)
            self.history_.append({
                "round": round_,
                "beta": beta,
                "trajectories": len(data),
                "samples": int(sum(np.asarray(t.actions).shape[0] for t in data)),
                "closed_loop_rmse": float(np.sqrt(np.mean(err**2))),
                "mean_return": float(np.mean(returns)),
                "failures": int(failures),
                "steps": [int(t.T) for t, _ in collected],
            })
            # A rollout shorter than the learner can fit on (a history window longer than a
            # policy that de-slotted at once) is measured above but not aggregated.
            usable = [(t, labels) for t, labels in collected if t.T >= self.learner.min_samples()]
            self.history_[-1]["dropped"] = len(collected) - len(usable)
            if round_ < int(self.iterations):
                data.extend(t for t, _ in usable)
                targets.extend(labels for _, labels in usable)
        self.policy_ = policy
        self.errors_ = np.array([h["closed_loop_rmse"] for h in self.history_])
        self.returns_ = np.array([h["mean_return"] for h in self.history_])
        self.trajectories_: list[Trajectory] = data
        self.targets_: list[np.ndarray] = targets
        return self
