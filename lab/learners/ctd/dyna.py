"""Trial-by-trial CTD learning (001 §2.1.1) and DYNA-CTD (001 §2.1.2; Sutton 1990): after
each real trial, "mental trials" in which the learned model of the dynamics replaces the real
system, with the same critic and actor updates as a real trial.

A mental trial integrates the agent's own model ``f(x, u) = (θ̇, θ̈)`` by Euler steps of the
control period, ``x ← x + Δt f(x, u)``: the learned model is fitted to forward differences of
the sampled states (:class:`~lab.learners.ctd.models.RFWRModel`), so an Euler step reproduces
the transitions it was trained on. The agent acts in it exactly as in the world (``act`` /
``observe``), with its exploration noise, and its critic and actor learn; its model does not
(learning f from its own predictions would only entrench its errors).

Choices where 001 is silent (ours): a mental trial is as long as a real one and starts from
the real trials' start distribution (for the swing-up: hanging, θ = π ± ``start_spread``, at
rest); the mental angular velocity is clipped to the fastest |θ̇| the model was trained on
(``RFWRModel.speed_seen_``; at most ``omega_max``, default 4π rad/s) because a local linear
model read beyond its data can run away: measured with a primed model after one real trial
(seed 0), mental swings ran into the 4π clip while the real ones peaked at 4.2 rad/s (and
at 9 rad/s in the next trials). Where no receptive field of the model is active RFWR predicts
0, so an unexplored state is a standstill, not an explosion.

What a real trial is measured by (the swing-up's T_up, say) belongs to the task: a learning
run takes the measures as functions of the trial's trajectory (``trial_measures``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from lab.data import Trajectory
from lab.learners.ctd.agent import CTDAgent
from lab.learners.ctd.state import wrap_state
from lab.rollout import rollout

__all__ = ["MENTAL_OMEGA_MAX", "learning_run", "mental_trial"]

MENTAL_OMEGA_MAX = 4.0 * np.pi  # rad/s, ours (see the module docstring)
_AGENT_MEASURES = ("mean_reward", "mean_abs_td")  # per real trial, from the agent's statistics


def mental_trial(agent: CTDAgent, steps: int, rng: np.random.Generator, *, start_angle: float = np.pi,
                 start_spread: float = 0.05, omega_max: float = MENTAL_OMEGA_MAX) -> tuple[np.ndarray, np.ndarray]:
    """One mental trial of ``steps`` control periods in ``agent.model``, from
    ``θ = start_angle + U(−start_spread, start_spread)`` at rest; returns the visited states
    ``(steps + 1, 2)`` and the actions taken ``(steps, 1)``. The agent's critic and actor learn
    as in a real trial; its model is left unchanged; the trial is closed (``end_trial``) and
    recorded in ``agent.trials_`` with ``mental = 1``.
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    if not (np.isfinite(omega_max) and omega_max > 0):
        raise ValueError(f"omega_max must be positive and finite, got {omega_max}")
    agent.reset()
    x = wrap_state([start_angle + rng.uniform(-start_spread, start_spread), 0.0])
    states = np.empty((steps + 1, 2))
    states[0] = x
    actions = np.empty((steps, 1))
    seen = getattr(agent.model, "speed_seen_", omega_max)
    speed_bound = min(omega_max, seen) if seen > 0 else omega_max  # a model with no data bounds nothing
    learning_model = agent.learn_model
    agent.learn_model = False
    try:
        done = agent.run_mental_trial(x, steps, speed_bound)  # the same loop, in one compiled call
        if done is not None:
            agent.end_trial(mental=True)
            return done
        for k in range(steps):
            u = agent.act(x)
            agent.observe(u)
            actions[k] = u
            x = x + agent.dt * np.asarray(agent.model.predict(x, u), dtype=np.float64)[:2]
            x[1] = np.clip(x[1], -speed_bound, speed_bound)
            x = wrap_state(x)
            states[k + 1] = x
        # As in lab.rollout.rollout, the state after the last action is not acted on.
        agent.end_trial(mental=True)
    finally:
        agent.learn_model = learning_model
    return states, actions


def learning_run(env, agent: CTDAgent, *, trials: int, steps: int, mental_trials: int = 0,
                 mental_start: tuple[float, float] | None = None,
                 trial_measures: Mapping[str, Callable[[Trajectory], float]] | None = None,
                 seed: int = 0) -> dict[str, np.ndarray]:
    """Trial-by-trial CTD learning in ``env`` (001 §2.1.1), with ``mental_trials`` DYNA trials
    of the same length in the agent's model after every real trial (001 §2.1.2).

    Each real trial starts from the env's start distribution, seeded by ``(seed, trial)``; the
    mental trials start at ``θ = angle + U(−spread, spread)``, at rest, with
    ``mental_start = (angle, spread)`` (required when there are mental trials: it should be
    the env's start distribution) drawn from a generator seeded by ``(seed, trial, 1)``.

    Returns one array per real trial and measure: first each of ``trial_measures``, in their
    order, applied to the real trial's trajectory (``name -> fn(trajectory) -> float``), then
    the agent's ``mean_reward`` and ``mean_abs_td`` of the real trial.
    """
    if trials < 1 or steps < 2 or mental_trials < 0:
        raise ValueError(f"need trials >= 1, steps >= 2 (a trial needs a transition), mental_trials >= 0; "
                         f"got {trials}, {steps}, {mental_trials}")
    if mental_trials and mental_start is None:
        raise ValueError("mental trials need mental_start = (angle, spread), the env's start distribution")
    measures = dict(trial_measures or {})
    clash = sorted(set(measures) & set(_AGENT_MEASURES))
    if clash:
        raise ValueError(f"trial_measures {clash} clash with the agent's own per-trial measures {_AGENT_MEASURES}")
    out: dict[str, list[float]] = {name: [] for name in (*measures, *_AGENT_MEASURES)}
    for trial in range(trials):
        trial_seed = int(np.random.SeedSequence([seed, trial]).generate_state(1)[0])
        traj = rollout(env, agent, steps=steps, seed=trial_seed)
        agent.end_trial()
        stats = agent.trials_[-1]
        for name, measure in measures.items():
            out[name].append(float(measure(traj)))
        for name in _AGENT_MEASURES:
            out[name].append(stats[name])
        rng = np.random.default_rng(np.random.SeedSequence([seed, trial, 1]))
        for _ in range(mental_trials):
            mental_trial(agent, steps, rng, start_angle=mental_start[0], start_spread=mental_start[1])
    return {k: np.asarray(v) for k, v in out.items()}
