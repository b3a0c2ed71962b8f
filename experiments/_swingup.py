"""What the swing-up experiments share (001 §2.1): 001's protocol numbers, the learner of
001 §2.1.1 built from ``lab.learners.ctd`` on the MJCF pendulum (its parts swappable), the
teacher's demonstrations, T_up and the trials to good performance, one learning run as a
record (with the critic's diagnostics against V*, ``_critic_diagnostics``), the run builder, the
T_up and critic-diagnostic figures and the golden tolerance.

The learner knows no pendulum; this module tells it the pendulum's control period and torque
limit, where the mental trials start (the env's start distribution) and how a trial is
measured (T_up), and gives it the true equations when the ``true`` model is asked for.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path

import numpy as np

import lab
from lab.angles import wrap_angle
from lab.data import Trajectory
from lab.domains.pendulum.constants import CONTROL_RATE_HZ, MAX_TORQUE, TRIAL_SECONDS, UP_INTERVAL
from lab.domains.pendulum.dynamics import PendulumDynamics
from lab.harness import Condition, GoldenTolerance, Records, Scale
from lab.harness.plots import learning_curves
from lab.learners.ctd.agent import CTDAgent
from lab.learners.ctd.critics import FieldTDCritic, LinearCritic, PeriodicRBF, RFWRCritic
from lab.learners.ctd.dyna import learning_run
from lab_experiments._critic_diagnostics import (DIAGNOSTICS, GREEDY_DIAGNOSTICS, critic_measures, diagnostic_grid,
                                                greedy_measures, true_value)

__all__ = [
    "DT", "EARLY_TRIALS", "FINAL_TRIALS", "critic_figure", "GOLDEN", "GOOD_TIME_UP", "LEARNING_RUNS", "MENTAL_TRIALS",
    "N_DEMONSTRATIONS", "ONE_FIT", "ONE_FIT_CRITIC", "RBF_CRITIC_ETA", "RFWR_CRITIC", "SMOOTHING", "TRIAL_SECONDS",
    "make_run", "mental_start", "one_fit_conditions", "one_fit_sentence", "plot_time_up", "rfwr_critic", "swingup_agent", "swingup_record", "teacher_demonstrations",
    "time_up", "time_up_figure", "trial_measures", "trials_to_reach",
]  # fmt: skip

# 001's protocol (TRIAL_SECONDS, 001: "Each trial lasted 60 seconds", is the domain's episode
# length and comes from lab.domains.pendulum.constants with the task's other numbers).
GOOD_TIME_UP = 45.0  # 001 Fig. 2: "Good performance is characterized by T_up > 45s"
N_DEMONSTRATIONS = 5  # 001: "5 successful trials starting from different initial conditions"
MENTAL_TRIALS = 5  # 001 §2.1.2: DYNA-CTD performs five "mental trials" after each real trial
LEARNING_RUNS = 10  # 001: "average of 10 learning trials"

# Ours.
EARLY_TRIALS = 3  # trials of "initial performance" (001 Fig. 2 shows it by eye)
FINAL_TRIALS = 5  # trials averaged into final_time_up
RBF_CRITIC_ETA = 5.0  # learning rate of the RBF critic: the one tests/test_ctd.py shows learning the swing-up
SMOOTHING = 3  # trials in the figures' trailing mean
# 001's learner's RFWR critic fits replayed λ-returns: at each trial's end (real or mental) 3 passes
# over the last 6 trials, the targets recomputed with the current V before each (issue 38, chosen
# on swingup-critic-variants' development seeds: the smallest memory that holds a DYNA round, and
# passes enough to move a target by more than one RFWR average). ONE_FIT_CRITIC is the critic
# before issue 38, one fit of the trial just ended, kept as a named condition beside it.
RFWR_CRITIC = {"replay_trials": 6, "replay_passes": 3}
ONE_FIT_CRITIC = {"replay_trials": 1, "replay_passes": 1}
ONE_FIT = "_one_fit"  # the suffix of a condition run with ONE_FIT_CRITIC (one_fit_conditions)
DT = 1.0 / CONTROL_RATE_HZ  # the agent's control period: the env's (001: "sampled at 60Hz")

# Seeded throughout: the same versions give bit-identical curves. 1e-9 relative absorbs only
# summation-order differences; a learning run is chaotic, so anything larger is a real change.
GOLDEN = GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic; a chaotic learning run amplifies any real change")


# ---------------------------------------------------------------------------------- measures


def time_up(theta: np.ndarray, dt: float) -> float:
    """001's T_up: the time the pendulum spent with θ ∈ [−π/2, π/2] (after wrapping)."""
    low, high = UP_INTERVAL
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


def trial_measures(env) -> dict[str, Callable[[Trajectory], float]]:
    """What ``learning_run`` measures of each real trial in the pendulum ``env``: T_up."""
    dt = env.unwrapped.dt
    return {"time_up": lambda trajectory: time_up(trajectory.states[:, 0], dt)}


def mental_start(env) -> tuple[float, float]:
    """The mental trials' start ``(angle, spread)``: the pendulum ``env``'s own start."""
    config = env.unwrapped.config
    return config.initial_angle, config.initial_angle_spread


# ---------------------------------------------------------------------------------- the learner


@functools.lru_cache(maxsize=1)
def teacher_demonstrations():
    """The teacher's five demonstrations in the default pendulum env (deterministic: no noise
    there, so every learning run is shown the same set; cached per process, ~10 s to plan)."""
    from lab.domains.pendulum.experts import DEMONSTRATION_SECONDS, swingup_demonstrations

    env = lab.make("pendulum", max_episode_steps=int(round(DEMONSTRATION_SECONDS * CONTROL_RATE_HZ)))
    demonstrations = swingup_demonstrations(env)
    count = len(demonstrations.trajectories)
    if count != N_DEMONSTRATIONS:
        raise ValueError(f"the teacher gave {count} demonstrations; 001 has {N_DEMONSTRATIONS}")
    return demonstrations


def rfwr_critic(*, seed: int, **options) -> RFWRCritic:
    """001's learner's RFWR critic (``RFWR_CRITIC`` over :class:`RFWRCritic`'s defaults),
    ``options`` overriding either (``ONE_FIT_CRITIC``: the critic before issue 38)."""
    return RFWRCritic(seed=seed, **{**RFWR_CRITIC, **options})


def swingup_agent(*, seed: int, prime_actor: bool = False, prime_model: bool = False, critic: str = "rfwr",
                  model: str = "rfwr", control: str = "actor", critic_options: dict | None = None,
                  demonstrations=None, **agent_kwargs) -> CTDAgent:
    """001 §2.1.1's learner: a :class:`CTDAgent` with RFWR critic (:func:`rfwr_critic`: replayed
    λ-returns), model and actor (the actor acts), primed as asked from ``demonstrations``
    (default: :func:`teacher_demonstrations`), at the pendulum's control period and torque
    limit. The agent's noise and its RFWR fields are seeded from ``seed``.

    Components can be swapped, alone or together, to find what limits learning: ``critic="rbf"``
    (Doya's linear critic on a periodic RBF grid), ``critic="fields"`` (RFWR's local linear
    fields learned by Doya's TD gradient step, :class:`FieldTDCritic`, at the RBF critic's η),
    ``model="true"`` (the pendulum's equations,
    :class:`~lab.domains.pendulum.dynamics.PendulumDynamics`) and ``control="value_gradient"``
    (u* acts instead of the actor). A primed model needs ``model="rfwr"``. ``critic_options``
    go to the critic's constructor (the RFWR critic's over ``RFWR_CRITIC``), ``agent_kwargs``
    to :class:`CTDAgent`'s (``c``, ``noise_sigma`` ...)."""
    if critic not in ("rfwr", "rbf", "fields"):
        raise ValueError(f"critic must be 'rfwr', 'rbf' or 'fields', got {critic!r}")
    if model not in ("rfwr", "true"):
        raise ValueError(f"model must be 'rfwr' or 'true', got {model!r}")
    if prime_model and model != "rfwr":
        raise ValueError(f"prime_model needs the learned model (model='rfwr'), got model={model!r}")
    seeds = np.random.SeedSequence([seed, 2]).generate_state(2)
    options = dict(critic_options or {})
    if critic == "rfwr":
        value = rfwr_critic(seed=int(seeds[0]), **options)
    elif critic == "fields":
        value = FieldTDCritic(**{"eta": RBF_CRITIC_ETA, **options})
    else:
        features = PeriodicRBF()
        value = LinearCritic(features, features.n_features, **{"eta": RBF_CRITIC_ETA, **options})
    dynamics = PendulumDynamics() if model == "true" else model
    agent = CTDAgent(dt=DT, u_max=MAX_TORQUE, critic=value, model=dynamics, control=control, seed=int(seeds[1]),
                     **agent_kwargs)
    if prime_actor or prime_model:
        agent.fit(teacher_demonstrations() if demonstrations is None else demonstrations,
                  actor=prime_actor, model=prime_model)
    return agent


def one_fit_conditions(conditions: tuple[Condition, ...]) -> tuple[Condition, ...]:
    """Each of ``conditions`` again with the critic before issue 38 (``ONE_FIT_CRITIC`` over the
    condition's own critic options), named ``<name>_one_fit``: the change of 001's learner's
    critic, side by side on the same seeds (for :func:`make_run`'s ``agent`` parameter)."""
    def one_fit(condition: Condition) -> Condition:
        agent = dict(condition.params.get("agent", {}))
        agent["critic_options"] = {**agent.get("critic_options", {}), **ONE_FIT_CRITIC}
        return Condition(condition.name + ONE_FIT, {**condition.params, "agent": agent})

    return tuple(one_fit(condition) for condition in conditions)


def one_fit_sentence(metrics: dict, conditions: tuple[Condition, ...]) -> str:
    """README's side-by-side of 001's learner's critic and the one before issue 38: for each of
    ``conditions`` that has its ``_one_fit`` twin, the runs reaching T_up > 45 s with each
    (read from metrics.json's ``metrics`` and ``runs``; "" if no condition has its twin)."""
    block, runs = metrics["metrics"], metrics["runs"]["per_condition"]
    pairs = [(c.name, c.name + ONE_FIT) for c in conditions if c.name in block and c.name + ONE_FIT in block]
    if not pairs:
        return ""
    counts = "; ".join(f"`{a}` {block[a]['trials_to_45s']['finite']} of {runs[a]}, one fit "
                       f"{block[b]['trials_to_45s']['finite']} of {runs[b]}" for a, b in pairs)
    return (f" Runs reaching T_up > {GOOD_TIME_UP:.0f} s with the critic's replayed λ-returns against the critic "
            f"before issue 38 (one fit per trial, the `{ONE_FIT[1:]}` conditions): {counts}.")


# ---------------------------------------------------------------------------------- jobs


def swingup_record(seed: int, *, trials: int, trial_seconds: float, mental_trials: int = 0,
                   prime_actor: bool = False, prime_model: bool = False, greedy_diagnostics: bool = False,
                   **agent_options) -> dict:
    """One learning run of :func:`swingup_agent` on the MJCF pendulum, as an experiment record:
    curves per real trial (``time_up``, ``mean_reward``, ``mean_abs_td``) and the metrics
    ``trials_to_45s`` (first trial from which 3 consecutive trials average T_up > 45 s, ``inf``
    if none: :func:`trials_to_reach`), ``early_time_up`` (mean
    T_up of the first ``EARLY_TRIALS``) and ``final_time_up`` (of the last ``FINAL_TRIALS``);
    the critic's diagnostics against V* per trial (``_critic_diagnostics.DIAGNOSTICS``, and with
    ``greedy_diagnostics`` also ``GREEDY_DIAGNOSTICS``, what the value-gradient policy makes of
    the critic) and each one's ``<name>_early`` and ``<name>_final`` means over the same trials.
    ``agent_options`` (``critic``, ``model``, ``control``, ``critic_options``, ``c`` ...) go to
    :func:`swingup_agent`."""
    steps = int(round(trial_seconds * CONTROL_RATE_HZ))
    env = lab.make("pendulum", max_episode_steps=steps)
    agent = swingup_agent(seed=seed, prime_actor=prime_actor, prime_model=prime_model, **agent_options)
    measures = {**trial_measures(env), **critic_measures(agent.critic),
                **(greedy_measures(agent) if greedy_diagnostics else {})}
    curves = learning_run(env, agent, trials=trials, steps=steps, mental_trials=mental_trials,
                          mental_start=mental_start(env), trial_measures=measures, seed=seed)
    t_up = curves["time_up"]
    metrics = {
        "trials_to_45s": trials_to_reach(t_up, GOOD_TIME_UP),
        "early_time_up": float(np.mean(t_up[:EARLY_TRIALS])),
        "final_time_up": float(np.mean(t_up[-FINAL_TRIALS:])),
    }
    for name in DIAGNOSTICS + (GREEDY_DIAGNOSTICS if greedy_diagnostics else ()):
        metrics[f"{name}_early"] = float(np.mean(curves[name][:EARLY_TRIALS]))
        metrics[f"{name}_final"] = float(np.mean(curves[name][-FINAL_TRIALS:]))
    return {"curves": curves, "metrics": metrics}


def make_run(**fixed) -> Callable[[Condition, int, Scale], dict]:
    """The job function ``run(condition, seed, scale)`` of a swing-up experiment: one
    :func:`swingup_record` with the scale's ``trials`` and ``trial_seconds``, the condition's
    parameters (a parameter ``agent``, a dict, is unpacked into :func:`swingup_agent`'s options)
    and ``fixed`` (options every condition shares, e.g. the learner's components)."""

    def run(condition: Condition, seed: int, scale: Scale) -> dict:
        options = dict(condition.params)
        agent = options.pop("agent", {})
        return swingup_record(seed, trials=scale.trials, trial_seconds=scale.trial_seconds, **fixed, **options, **agent)

    return run


# ---------------------------------------------------------------------------------- figures


def plot_time_up(records: Records, path: Path, *, title: str, xlabel: str = "trial",
                 conditions: list[str] | None = None) -> Path:
    """T_up learning curves, a trailing mean of ``SMOOTHING`` trials, with 001's good (45 s)
    dashed."""
    return learning_curves(records, "time_up", path, conditions=conditions, hline=GOOD_TIME_UP, smoothing=SMOOTHING,
                           title=title, xlabel=xlabel, ylabel=f"T_up (s), trailing mean of {SMOOTHING}")


def critic_figure(records: Records, out_dir: Path) -> list[Path]:
    """The critic's error against V* on the task's grid (V = 0 and the best constant value
    dashed) and the fraction of the grid its trusted fields cover, per condition and trial."""
    truth = true_value()(diagnostic_grid())
    references = {"V = 0": float(np.sqrt(np.mean(truth**2))), "best constant V": float(truth.std())}
    return [learning_curves(records, "critic_error_grid", out_dir / "critic_error_grid.png", smoothing=1,
                            hline=references, title="The critic against V*: RMSE on the task's region",
                            ylabel="RMSE of V against V*"),
            learning_curves(records, "critic_coverage_grid", out_dir / "critic_coverage_grid.png", smoothing=1,
                            hline=None, title="The critic's extent: fraction of the task's region a trusted field covers",
                            ylabel="fraction of the grid covered")]


def time_up_figure(filename: str, title: str, *, xlabel: str = "trial",
                   conditions: tuple[Condition, ...] | None = None) -> Callable[[Records, Path], list[Path]]:
    """A figure function ``(records, out_dir) -> [path]`` drawing :func:`plot_time_up` of
    ``conditions`` (default: every condition) into ``out_dir / filename``."""
    names = None if conditions is None else [c.name for c in conditions]

    def figure_time_up(records: Records, out_dir: Path) -> list[Path]:
        shown = None if names is None else [c for c in names if c in records.conditions]
        return [plot_time_up(records, out_dir / filename, title=title, xlabel=xlabel, conditions=shown)]

    return figure_time_up
