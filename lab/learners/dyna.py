"""Trial-by-trial CTD learning on the pendulum (001 §2.1.1), and DYNA-CTD (001 §2.1.2;
Sutton 1990): after each real trial, "mental trials" in which the
learned model of the dynamics replaces the real pendulum, with the same critic and actor
updates as a real trial.

A mental trial integrates the agent's own model ``f(x, u) = (θ̇, θ̈)`` by Euler steps of the
control period, ``x ← x + Δt f(x, u)``: the learned model is fitted to forward differences of
the sampled states (:class:`~lab.learners.ctd.RFWRModel`), so an Euler step reproduces the
transitions it was trained on. The agent acts in it exactly as in the world (``act`` /
``observe``), with its exploration noise, and its critic and actor learn; its model does not
(learning f from its own predictions would only entrench its errors).

Choices where 001 is silent (ours): a mental trial is as long as a real one and starts from
the real trials' start distribution (hanging, θ = π ± ``start_spread``, at rest); the
mental angular velocity is clipped to the fastest |θ̇| the model was trained on
(``RFWRModel.speed_seen_``; at most ``omega_max``, default 4π rad/s) because a local linear
model read beyond its data can run away: measured with a primed model after one real trial
(seed 0), mental swings ran into the 4π clip while the real ones peaked at 4.2 rad/s (and
at 9 rad/s in the next trials). Where no
receptive field of the model is active RFWR predicts 0, so an unexplored state is a
standstill, not an explosion.
"""

from __future__ import annotations

import functools

import numpy as np

from lab.angles import wrap_angle
from lab.learners.ctd import CTDAgent, wrap_state
from lab.paper_facts import PENDULUM
from lab.rollout import rollout

__all__ = ["EARLY_TRIALS", "FINAL_TRIALS", "GOOD_TIME_UP", "MENTAL_OMEGA_MAX", "learning_run", "mental_trial",
           "swingup_agent", "swingup_record", "teacher_demonstrations", "time_up", "trials_to_reach"]

MENTAL_OMEGA_MAX = 4.0 * np.pi  # rad/s, ours (see the module docstring)
GOOD_TIME_UP = PENDULUM.good_t_up_seconds  # 001 Fig. 2: "Good performance is characterized by T_up > 45s"
EARLY_TRIALS = 3  # trials of "initial performance" (ours; 001 Fig. 2 shows it by eye)
FINAL_TRIALS = 5  # trials averaged into final_time_up (ours)
RBF_CRITIC_ETA = 5.0  # learning rate of the RBF critic: the one tests/test_ctd.py shows learning the swing-up


def mental_trial(agent: CTDAgent, steps: int, rng: np.random.Generator, *, start_angle: float = np.pi,
                 start_spread: float = 0.05, omega_max: float = MENTAL_OMEGA_MAX) -> tuple[np.ndarray, np.ndarray]:
    """One mental trial of ``steps`` control periods in ``agent.model``; returns the visited
    states ``(steps + 1, 2)`` and the actions taken ``(steps, 1)``. The agent's critic and actor learn as in a real trial; its model
    is left unchanged; the trial is closed (``end_trial``) and recorded in ``agent.trials_``
    with ``mental = 1``.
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


def time_up(theta: np.ndarray, dt: float) -> float:
    """001's T_up: the time the pendulum spent with θ ∈ [−π/2, π/2] (after wrapping)."""
    low, high = PENDULUM.up_interval
    theta = wrap_angle(np.asarray(theta, dtype=np.float64))
    return float(np.count_nonzero((theta >= low) & (theta <= high)) * dt)


def trials_to_reach(values: np.ndarray, threshold: float, window: int = 3) -> float:
    """The 1-based index of the first trial of the first ``window`` consecutive trials whose
    mean exceeds ``threshold``: from that trial on the run is good, on average over it and the
    next ``window − 1`` (so one lucky trial does not count, and a primed actor that succeeds
    once before the critic takes over has not learned; 001 reads the crossing off smoothed
    curves). Knowing it takes ``window − 1`` more trials, so the last ``window − 1`` trials of a
    run cannot start one. ``inf`` if no complete window exceeds ``threshold`` (right-censored:
    the run had not got there when it stopped)."""
    v = np.asarray(values, dtype=np.float64)
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    if v.size < window:
        return float("inf")
    means = np.convolve(v, np.ones(window) / window, mode="valid")
    above = np.flatnonzero(means > threshold)
    return float(above[0] + 1) if above.size else float("inf")


def learning_run(env, agent: CTDAgent, *, trials: int, steps: int, mental_trials: int = 0,
                 seed: int = 0) -> dict[str, np.ndarray]:
    """Trial-by-trial CTD learning in ``env`` (001 §2.1.1), with ``mental_trials`` DYNA trials
    of the same length in the agent's model after every real trial (001 §2.1.2).

    Each real trial starts from the env's start distribution, seeded by ``(seed, trial)``; the
    mental trials' starts are drawn from a generator seeded by ``(seed, trial, 1)``. Returns per
    real trial: ``time_up`` (T_up, s), ``mean_reward`` and ``mean_abs_td`` (of the real trial).
    """
    if trials < 1 or steps < 2 or mental_trials < 0:
        raise ValueError(f"need trials >= 1, steps >= 2 (a trial needs a transition), mental_trials >= 0; "
                         f"got {trials}, {steps}, {mental_trials}")
    base = env.unwrapped
    out = {"time_up": [], "mean_reward": [], "mean_abs_td": []}
    for trial in range(trials):
        trial_seed = int(np.random.SeedSequence([seed, trial]).generate_state(1)[0])
        traj = rollout(env, agent, steps=steps, seed=trial_seed)
        agent.end_trial()
        stats = agent.trials_[-1]
        out["time_up"].append(time_up(traj.states[:, 0], base.dt))
        out["mean_reward"].append(stats["mean_reward"])
        out["mean_abs_td"].append(stats["mean_abs_td"])
        rng = np.random.default_rng(np.random.SeedSequence([seed, trial, 1]))
        for _ in range(mental_trials):
            mental_trial(agent, steps, rng, start_angle=base.config.initial_angle,
                         start_spread=base.config.initial_angle_spread)
    return {k: np.asarray(v) for k, v in out.items()}


@functools.lru_cache(maxsize=1)
def teacher_demonstrations():
    """The teacher's five demonstrations in the default pendulum env (deterministic: no noise
    there, so every learning run is shown the same set; cached per process, ~10 s to plan)."""
    import lab
    from lab.experts.swingup import DEMONSTRATION_SECONDS, swingup_demonstrations

    env = lab.make("pendulum", max_episode_steps=int(round(DEMONSTRATION_SECONDS * PENDULUM.control_rate_hz)))
    return swingup_demonstrations(env)


def swingup_agent(*, seed: int, prime_actor: bool = False, prime_model: bool = False, critic: str = "rfwr",
                  model: str = "rfwr", control: str = "actor", critic_options: dict | None = None,
                  demonstrations=None, **agent_kwargs) -> CTDAgent:
    """001 §2.1.1's learner: a :class:`CTDAgent` with RFWR critic, model and actor (the actor
    acts), primed as asked from ``demonstrations`` (default: :func:`teacher_demonstrations`).
    The agent's noise and its RFWR fields are seeded from ``seed``.

    Components can be swapped, alone or together, to find what limits learning: ``critic="rbf"`` (Doya's linear
    critic on a periodic RBF grid), ``model="true"`` (the pendulum's equations) and
    ``control="value_gradient"`` (u* acts instead of the actor). A primed model needs
    ``model="rfwr"``. ``critic_options`` go to the critic's constructor, ``agent_kwargs`` to
    :class:`CTDAgent`'s (``c``, ``noise_sigma`` ...)."""
    from lab.learners.ctd import LinearCritic, PeriodicRBF, RFWRCritic

    if critic not in ("rfwr", "rbf"):
        raise ValueError(f"critic must be 'rfwr' or 'rbf', got {critic!r}")
    if prime_model and model != "rfwr":
        raise ValueError(f"prime_model needs the learned model (model='rfwr'), got model={model!r}")
    seeds = np.random.SeedSequence([seed, 2]).generate_state(2)
    options = dict(critic_options or {})
    if critic == "rfwr":
        value = RFWRCritic(seed=int(seeds[0]), **options)
    else:
        features = PeriodicRBF()
        value = LinearCritic(features, features.n_features, **{"eta": RBF_CRITIC_ETA, **options})
    agent = CTDAgent(critic=value, model=model, control=control, seed=int(seeds[1]), **agent_kwargs)
    if prime_actor or prime_model:
        agent.prime(teacher_demonstrations() if demonstrations is None else demonstrations,
                    actor=prime_actor, model=prime_model)
    return agent


def swingup_record(seed: int, *, trials: int, trial_seconds: float, mental_trials: int = 0,
                   prime_actor: bool = False, prime_model: bool = False, **agent_options) -> dict:
    """One learning run of :func:`swingup_agent` on the MJCF pendulum, as an experiment record:
    curves per real trial (``time_up``, ``mean_reward``, ``mean_abs_td``) and the metrics
    ``trials_to_45s`` (first trial from which 3 consecutive trials average T_up > 45 s, ``inf``
    if none: :func:`trials_to_reach`), ``early_time_up`` (mean
    T_up of the first ``EARLY_TRIALS``) and ``final_time_up`` (of the last ``FINAL_TRIALS``).
    ``agent_options`` (``critic``, ``model``, ``control``, ``critic_options``, ``c`` ...) go to
    :func:`swingup_agent`."""
    import lab

    steps = int(round(trial_seconds * PENDULUM.control_rate_hz))
    env = lab.make("pendulum", max_episode_steps=steps)
    agent = swingup_agent(seed=seed, prime_actor=prime_actor, prime_model=prime_model, **agent_options)
    curves = learning_run(env, agent, trials=trials, steps=steps, mental_trials=mental_trials, seed=seed)
    t_up = curves["time_up"]
    return {
        "curves": curves,
        "metrics": {
            "trials_to_45s": trials_to_reach(t_up, GOOD_TIME_UP),
            "early_time_up": float(np.mean(t_up[:EARLY_TRIALS])),
            "final_time_up": float(np.mean(t_up[-FINAL_TRIALS:])),
        },
    }
