"""001 §2.2's learning trial from a demonstration, shared by the cart-pole experiments that run
it: the job of cartpole-lqr and, over kinds and levels of noise, of cartpole-q-noise, with its
one-shot test and golden tolerance.

Experiments import this helper, never each other. A helper's whole text is in the fingerprint of
every job that imports it, so a change here stales both experiments' records (and no other's).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

import lab
from lab.experts import LQRPolicy, lqr
from lab.harness import Condition, GoldenTolerance, Records, Scale
from lab.learners.lqr.linear_fit import fit_linear_model, fit_linear_policy
from lab.learners.lqr.lqr_q import QLearningLQR
from lab.learners.lqr.lqr_v import ModelBasedVLearningLQR, offline_policy_iteration
from lab.domains.cartpole.constants import CONTROL_RATE_HZ, NOMINAL_SENSOR_STD
from lab.rollout import rollout

DEMO_SECONDS = 30.0  # 001 §2.2: "a 30 second demonstration"
PROCESS_NOISE_N = 0.2  # std of the unmeasured force on the cart (N), ours
HUMAN_FORCE_NOISE_N = 0.2  # the demonstrator's imprecision on its own force (N), measured, ours
DEMONSTRATOR_Q, DEMONSTRATOR_R = np.eye(4), 1.0  # the modelled human's (gentler) cost, ours
STEPS_PER_ITERATION = 600  # 10 s at 60 Hz: 001's 12 steps in ~120 s
EXPLORATION_Q = 2.0  # N; Q-learning must excite u to tell H12 from H22
GAMMA = 1.0
GAIN_TOLERANCE = 0.05  # "basically indistinguishable from the optimal policy": < 5 % error

def seed_for(*parts: int) -> int:
    return int(np.random.SeedSequence(list(parts)).generate_state(1)[0])


# The trial's noise (the demonstration's is fixed: the process noise and the demonstrator's
# imprecision above). Conditions may set any of these; sensor noise is in units of
# cartpole-noise's nominal encoder levels.
TRIAL_NOISE = {"process_noise": PROCESS_NOISE_N, "actuator_noise": 0.0, "sensor_noise_scale": 0.0}


def make_trial_env(condition: Condition, steps: int):
    noise = {key: float(condition.params.get(key, default)) for key, default in TRIAL_NOISE.items()}
    return lab.make("cartpole", disturbance_std={"slider": noise["process_noise"]},
                    actuator_noise_std=noise["actuator_noise"],
                    sensor_noise_std={name: std * noise["sensor_noise_scale"] for name, std in NOMINAL_SENSOR_STD.items()},
                    max_episode_steps=steps)


def exact_improvement(A, B, Q, R, K):
    """The greedy gain of the exact (undiscounted) Q-function of ``u = -K x`` on the linear
    model ``(A, B)``: ``(R + B' P B)^-1 B' P A`` with ``P`` the policy's cost-to-go."""
    closed = A - B @ K
    P = scipy.linalg.solve_discrete_lyapunov(closed.T, Q + K.T @ R @ K)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def learning_trial(condition: Condition, seed: int, scale: Scale) -> dict:
    """One run of 001 §2.2: the demonstration, K_demo and f_demo from it, then one trial of the
    condition's learner (``learner`` q or v, its ``estimator``/``planner`` and ``start``; any
    ``TRIAL_NOISE`` key overrides the trial's noise); the job of cartpole-lqr and cartpole-q-noise."""
    steps = int(round(scale.trial_seconds * CONTROL_RATE_HZ))
    env = lab.make("cartpole", disturbance_std={"slider": PROCESS_NOISE_N}, max_episode_steps=steps)
    # The demonstrator's own actions are exploration-free but executed imprecisely; the force it
    # applied is what a demonstration records (and what excites f_demo's regression).
    demo_env = lab.make("cartpole", disturbance_std={"slider": PROCESS_NOISE_N},
                        actuator_noise_std=HUMAN_FORCE_NOISE_N, max_episode_steps=steps)
    base = env.unwrapped
    Q, R = np.diag(base.config.Q_diag), np.array([[base.config.R]])
    A, B = base.linearize(np.zeros(4), np.zeros(1))
    K_opt = lqr(np.sqrt(GAMMA) * A, np.sqrt(GAMMA) * B, Q, R, discrete=True).K

    def gain_error(K):
        return float(np.linalg.norm(K - K_opt) / np.linalg.norm(K_opt))

    demonstrator = LQRPolicy(lqr(A, B, DEMONSTRATOR_Q, DEMONSTRATOR_R, discrete=True).K,
                             action_low=base.action_space.low, action_high=base.action_space.high)
    demo = rollout(demo_env, demonstrator, steps=int(DEMO_SECONDS * CONTROL_RATE_HZ), seed=seed_for(seed, 0))
    K_demo, _ = fit_linear_policy(demo)
    A_demo, B_demo, model_fit = fit_linear_model(demo)
    scale_zu = np.append(demo.observations.std(axis=0), demo.actions.std(axis=0))
    common = dict(gamma=GAMMA, steps_per_iteration=STEPS_PER_ITERATION, seed=seed_for(seed, 1), feature_scale=scale_zu)
    metrics = {"demo_gain_error": gain_error(K_demo)}

    if condition.learner == "q":
        K0 = K_demo if condition.start == "demo" else K_demo * np.array([-1.0, -1.0, 1.0, 1.0])
        metrics["initial_closed_loop_radius"] = float(np.max(np.abs(np.linalg.eigvals(A - B @ K0))))
        learner = QLearningLQR(Q, R, K0, estimator=condition.estimator,
                               exploration_std=condition.params.get("exploration_std", EXPLORATION_Q),
                               learn_from_executed=condition.params.get("learn_from_executed", True), **common)
    else:
        if condition.start == "none":
            K_off, _, offline_gains = offline_policy_iteration(A_demo, B_demo, Q, R, gamma=GAMMA)
            metrics.update(offline_gain_error=gain_error(K_off), offline_iterations=len(offline_gains))
        # A model-based learner needs no action exploration (the model supplies dx'/du), and
        # exploration only adds variance to its value estimate; process noise excites the model.
        learner = ModelBasedVLearningLQR(Q, R, K_demo if condition.start == "demo" else None, A_demo, B_demo,
                                         model_gram=model_fit.gram, planner=condition.planner,
                                         exploration_std=0.0, **common)
    trial_env = make_trial_env(condition, steps)
    trial = rollout(trial_env, learner, steps=steps, seed=seed_for(seed, 2))

    dt = base.dt
    errors = [gain_error(it.K) for it in learner.history_]
    iteration_steps = [it.step for it in learner.history_]
    if condition.learner == "q" and condition.start == "demo" and len(learner.history_) > 1:
        # The first evaluation's bias, directly: its greedy gain against the exact improvement of
        # K0 on the linearisation (a biased Q estimate shows here before any feedback compounds it).
        K1 = learner.history_[1].K if learner.history_[1].accepted else np.full_like(K0, np.nan)
        K1_exact = exact_improvement(A, B, Q, R, K0)
        metrics["first_improvement_error"] = float(np.linalg.norm(K1 - K1_exact) / np.linalg.norm(K1_exact))
    reached = [k for k, e in enumerate(errors) if e < GAIN_TOLERANCE]
    first = reached[0] if reached else None
    outcome, cost_per_second = _trial_outcome(trial, trial_env, steps, Q, R)
    metrics.update(
        **outcome,
        pi_steps_to_5pct=float(first) if first is not None else float("nan"),
        seconds_to_5pct=iteration_steps[first] * dt if first is not None else float("nan"),
        final_gain_error=errors[-1],
        min_gain_error=min(errors),
    )
    return {"curves": {"gain_error": errors, "cost_per_second": cost_per_second}, "metrics": metrics}


def _trial_outcome(trial, trial_env, steps: int, Q: np.ndarray, R: np.ndarray) -> tuple[dict, np.ndarray]:
    """How the learning trial ended (failed, how, seconds balanced, the largest excursions) and
    its one-step cost averaged per second."""
    base = trial_env.unwrapped
    theta = trial.states[:, 2]
    dropped = bool(trial.info["terminated"]) or trial.T < steps
    # The state that ended an episode is not a row of the trajectory (rows are states acted on).
    final = base.state()
    cost = np.einsum("ij,j,ij->i", trial.states, np.diag(Q), trial.states) + R[0, 0] * trial.actions[:, 0] ** 2
    per_second = int(round(1 / base.dt))
    n_seconds = len(cost) // per_second
    outcome = dict(
        dropped=float(dropped),  # the episode failed: pole past 12 degrees or cart off the rails
        pole_fell=float(bool(abs(final[2]) > base.config.fail_angle)),
        left_rails=float(bool(abs(final[0]) > base.config.rail_limit)),
        seconds_balanced=trial.T * base.dt,
        max_abs_theta_deg=float(np.degrees(np.max(np.abs(theta)))),
        max_abs_x=float(np.max(np.abs(trial.states[:, 0]))),
    )
    return outcome, cost[: n_seconds * per_second].reshape(n_seconds, per_second).mean(axis=1)


def one_shot_runs(records: Records, condition: str) -> np.ndarray:
    """Per run: learned in one trial, i.e. got within 5 % of the optimal gain and is still there
    at the end of the trial, without a failure."""
    steps = records.metric(condition, "pi_steps_to_5pct")
    final = records.metric(condition, "final_gain_error")
    return (records.metric(condition, "dropped") == 0) & np.isfinite(steps) & (final < GAIN_TOLERANCE)


# The learning trial is deterministic given seed and versions; the learners' least-squares solves
# are its most round-off-sensitive step, and 1e-6 relative still flags any change of behaviour.
LEARNING_TRIAL_GOLDEN = GoldenTolerance(atol=1e-12, rtol=1e-6, why="deterministic; LSQ round-off only")
