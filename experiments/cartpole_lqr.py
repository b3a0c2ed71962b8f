"""Cart-pole LQR from a demonstration (001 §2.2, Figure 4).

A modelled human balances the noisy cart-pole for 30 s; from that demonstration the learners
take a policy ``K_demo`` (regression of F on the state) and a model ``f_demo = [A B]``
(regression of x_t on x_{t-1}, F_{t-1}), then learn online in one continuous trial:

- ``q_learning``: Bradtke's Q-learning, RLS policy evaluation, from K_demo (001 §2.2.1);
- ``q_lstd``: the same with LSTD-Q, unbiased under process noise;
- ``v_model_online``: model-based V-learning (001 Eq. 6) from K_demo, model refined online;
- ``v_model_offline``: off-line policy iteration from H = I on f_demo (no initial policy),
  re-planned on the refined model after every phase;
- ``q_from_unstable``: Q-learning (RLS) from a non-stabilising gain;
- ``q_learning_no_process_noise``: Q-learning (RLS) with the disturbance switched off
  (an investigation of why RLS fails under process noise).

Choices where 001 is silent (each also in the module constants below):
the demonstrator is an LQR for a gentler cost (Q = I, R = 1), stabilising but 70 % away from
the task's optimal gain, standing in for 001's human; "noisy" is an unmeasured Gaussian
force of 0.2 N on the cart, redrawn every control step (process noise: neither the
demonstration's recorded force nor the learner sees it; the state is measured exactly), and
the demonstrator executes its own force with a 0.2 N error that the recording does capture;
gamma = 1 and the reference gain is the undiscounted Riccati solution of the MJCF
linearisation; a policy-evaluation phase is 600 transitions (10 s), so 12 phases are 001's
"about 120 seconds (12 policy iteration steps)".
"""

from __future__ import annotations

import sys

import numpy as np
import scipy.linalg

import lab
from lab.experts import LQRPolicy, lqr
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim, mean_ci
from lab.harness.plots import learning_curves
from lab.learners.lqr.linear_fit import fit_linear_model, fit_linear_policy
from lab.learners.lqr.lqr_q import QLearningLQR
from lab.learners.lqr.lqr_v import ModelBasedVLearningLQR, offline_policy_iteration
from lab.domains.cartpole.constants import CONTROL_RATE_HZ
from lab.rollout import rollout
from lab_experiments.cartpole_noise import NOMINAL_STD

DEMO_SECONDS = 30.0  # 001 §2.2: "a 30 second demonstration"
PROCESS_NOISE_N = 0.2  # std of the unmeasured force on the cart (N), ours
HUMAN_FORCE_NOISE_N = 0.2  # the demonstrator's imprecision on its own force (N), measured, ours
DEMONSTRATOR_Q, DEMONSTRATOR_R = np.eye(4), 1.0  # the modelled human's (gentler) cost, ours
STEPS_PER_ITERATION = 600  # 10 s at 60 Hz: 001's 12 steps in ~120 s
EXPLORATION_Q = 2.0  # N; Q-learning must excite u to tell H12 from H22
GAMMA = 1.0
GAIN_TOLERANCE = 0.05  # "basically indistinguishable from the optimal policy": < 5 % error
SUCCESS_FRACTION = 0.9  # a claim over seeds holds in at least 90 % of them

CONDITIONS = (
    Condition("q_learning", {"learner": "q", "estimator": "rls", "start": "demo"}),
    Condition("q_lstd", {"learner": "q", "estimator": "lstd", "start": "demo"}),
    Condition("v_model_online", {"learner": "v", "planner": "td", "start": "demo"}),
    Condition("v_model_offline", {"learner": "v", "planner": "mental", "start": "none"}),
    Condition("q_from_unstable", {"learner": "q", "estimator": "rls", "start": "unstable"}),
    # Investigation: Bradtke's RLS without the force disturbance, to separate its
    # errors-in-variables bias under process noise from everything else.
    Condition("q_learning_no_process_noise", {"learner": "q", "estimator": "rls", "start": "demo", "process_noise": 0.0}),
)


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence(list(parts)).generate_state(1)[0])


# The trial's noise (the demonstration's is fixed: the process noise and the demonstrator's
# imprecision above). Conditions may set any of these; sensor noise is in units of
# cartpole-noise's nominal encoder levels.
TRIAL_NOISE = {"process_noise": PROCESS_NOISE_N, "actuator_noise": 0.0, "sensor_noise_scale": 0.0}


def _trial_env(condition: Condition, steps: int):
    noise = {key: float(condition.params.get(key, default)) for key, default in TRIAL_NOISE.items()}
    return lab.make("cartpole", disturbance_std={"slider": noise["process_noise"]},
                    actuator_noise_std=noise["actuator_noise"],
                    sensor_noise_std={name: std * noise["sensor_noise_scale"] for name, std in NOMINAL_STD.items()},
                    max_episode_steps=steps)


def exact_improvement(A, B, Q, R, K):
    """The greedy gain of the exact (undiscounted) Q-function of ``u = -K x`` on the linear
    model ``(A, B)``: ``(R + B' P B)^-1 B' P A`` with ``P`` the policy's cost-to-go."""
    closed = A - B @ K
    P = scipy.linalg.solve_discrete_lyapunov(closed.T, Q + K.T @ R @ K)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def run(condition: Condition, seed: int, scale: Scale) -> dict:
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
    demo = rollout(demo_env, demonstrator, steps=int(DEMO_SECONDS * CONTROL_RATE_HZ), seed=_seed(seed, 0))
    K_demo, _ = fit_linear_policy(demo)
    A_demo, B_demo, model_fit = fit_linear_model(demo)
    scale_zu = np.append(demo.observations.std(axis=0), demo.actions.std(axis=0))
    common = dict(gamma=GAMMA, steps_per_iteration=STEPS_PER_ITERATION, seed=_seed(seed, 1), feature_scale=scale_zu)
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
    trial_env = _trial_env(condition, steps)
    trial = rollout(trial_env, learner, steps=steps, seed=_seed(seed, 2))

    dt = base.dt
    errors = [gain_error(it.K) for it in learner.history_]
    iteration_steps = [it.step for it in learner.history_]
    theta = trial.states[:, 2]
    dropped = bool(trial.info["terminated"]) or trial.T < steps
    # The state that ended an episode is not a row of the trajectory (rows are states acted on).
    final = trial_env.unwrapped.state()
    pole_fell = bool(abs(final[2]) > base.config.fail_angle)
    left_rails = bool(abs(final[0]) > base.config.rail_limit)
    cost = np.einsum("ij,j,ij->i", trial.states, np.diag(Q), trial.states) + R[0, 0] * trial.actions[:, 0] ** 2
    per_second = int(round(1 / dt))
    n_seconds = len(cost) // per_second
    if condition.learner == "q" and condition.start == "demo" and len(learner.history_) > 1:
        # The first evaluation's bias, directly: its greedy gain against the exact improvement of
        # K0 on the linearisation (a biased Q estimate shows here before any feedback compounds it).
        K1 = learner.history_[1].K if learner.history_[1].accepted else np.full_like(K0, np.nan)
        K1_exact = exact_improvement(A, B, Q, R, K0)
        metrics["first_improvement_error"] = float(np.linalg.norm(K1 - K1_exact) / np.linalg.norm(K1_exact))
    reached = [k for k, e in enumerate(errors) if e < GAIN_TOLERANCE]
    first = reached[0] if reached else None
    metrics.update(
        dropped=float(dropped),  # the episode failed: pole past 12 degrees or cart off the rails
        pole_fell=float(pole_fell),
        left_rails=float(left_rails),
        seconds_balanced=trial.T * dt,
        max_abs_theta_deg=float(np.degrees(np.max(np.abs(theta)))),
        max_abs_x=float(np.max(np.abs(trial.states[:, 0]))),
        pi_steps_to_5pct=float(first) if first is not None else float("nan"),
        seconds_to_5pct=iteration_steps[first] * dt if first is not None else float("nan"),
        final_gain_error=errors[-1],
        min_gain_error=min(errors),
    )
    return {
        "curves": {
            "gain_error": errors,
            "cost_per_second": cost[: n_seconds * per_second].reshape(n_seconds, per_second).mean(axis=1),
        },
        "metrics": metrics,
    }


def one_shot_runs(records: Records, condition: str) -> np.ndarray:
    """Per run: learned in one trial, i.e. got within 5 % of the optimal gain and is still there
    at the end of the trial, without a failure."""
    steps = records.metric(condition, "pi_steps_to_5pct")
    final = records.metric(condition, "final_gain_error")
    return (records.metric(condition, "dropped") == 0) & np.isfinite(steps) & (final < GAIN_TOLERANCE)


def _one_shot(records: Records, condition: str):
    dropped = records.metric(condition, "dropped")
    steps = records.metric(condition, "pi_steps_to_5pct")
    final = records.metric(condition, "final_gain_error")
    ok = one_shot_runs(records, condition)
    seconds = records.metric(condition, "seconds_to_5pct")
    return bool(np.mean(ok) >= SUCCESS_FRACTION), {
        "seeds_one_shot": f"{int(ok.sum())}/{ok.size}",
        "seeds_dropped": f"{int(dropped.sum())}/{dropped.size}",
        "seeds_pole_fell": f"{int(records.metric(condition, 'pole_fell').sum())}/{dropped.size}",
        "median_final_gain_error": float(np.median(final)),
        "median_pi_steps_to_5pct": float(np.nanmedian(steps)) if np.any(np.isfinite(steps)) else None,
        "median_seconds_to_5pct": float(np.nanmedian(seconds)) if np.any(np.isfinite(seconds)) else None,
        "median_min_gain_error": float(np.median(records.metric(condition, "min_gain_error"))),
    }


ONE_SHOT_EXPECTED = ("no failure (pole past 12 deg or cart off the rails), gain error below 5 % and still below "
                     "it at the end, in >= 90 % of seeds; 001: about 12 policy-iteration steps in 120 s")


@claim("q_one_shot", "Q-learning (RLS) from K_demo learns balancing in one trial without dropping the pole",
       expected=ONE_SHOT_EXPECTED)
def q_one_shot(records):
    return _one_shot(records, "q_learning")


@claim("q_lstd_one_shot", "LSTD-Q from K_demo learns balancing in one trial without dropping the pole (lab extension)",
       expected=ONE_SHOT_EXPECTED)
def q_lstd_one_shot(records):
    return _one_shot(records, "q_lstd")


@claim("q_one_shot_without_process_noise", "Investigation: with the force disturbance off, Q-learning (RLS) from "
       "K_demo is one-shot, so its failure under noise is the estimator's bias, not the setup (lab extension)",
       expected=ONE_SHOT_EXPECTED)
def q_one_shot_without_process_noise(records):
    return _one_shot(records, "q_learning_no_process_noise")


@claim("v_one_shot", "Model-based V-learning from K_demo and f_demo learns in one trial without dropping the pole",
       expected="001: qualitatively indistinguishable from Figure 4 (same criterion as q_one_shot)")
def v_one_shot(records):
    return _one_shot(records, "v_model_online")


@claim("offline_from_identity", "Off-line policy iteration from H = I on f_demo reaches the optimal gain with no "
       "stabilising initial policy", expected="gain error < 5 % in >= 90 % of seeds")
def offline_from_identity(records):
    errors = records.metric("v_model_offline", "offline_gain_error")
    ok = errors < GAIN_TOLERANCE
    return bool(np.mean(ok) >= SUCCESS_FRACTION), {
        "seeds_below_5pct": f"{int(ok.sum())}/{ok.size}",
        "median_gain_error": float(np.median(errors)),
        "median_iterations": float(np.median(records.metric("v_model_offline", "offline_iterations"))),
    }


@claim("q_needs_stabilising_policy", "Q-learning from a non-stabilising gain drops the pole or diverges",
       expected="start gain unstable (closed-loop spectral radius > 1) in every seed and a failure in >= 90 % of "
                "seeds (001: 'cannot learn without a stabilizing initial policy')")
def q_needs_stabilising_policy(records):
    dropped = records.metric("q_from_unstable", "dropped")
    radius = records.metric("q_from_unstable", "initial_closed_loop_radius")
    return bool(np.all(radius > 1) and np.mean(dropped) >= SUCCESS_FRACTION), {
        "min_initial_radius": float(np.min(radius)),
        "seeds_dropped": f"{int(dropped.sum())}/{dropped.size}",
        "seeds_pole_fell": f"{int(records.metric('q_from_unstable', 'pole_fell').sum())}/{dropped.size}",
        "median_seconds_balanced": float(np.median(records.metric("q_from_unstable", "seconds_balanced"))),
    }


def aggregates(records: Records) -> dict:
    """``metrics.q.*`` (q_learning), ``metrics.v.*`` (v_model_online), ``metrics.lstd.*`` (q_lstd)
    and ``metrics.q_without_noise.*`` (q_learning_no_process_noise)."""
    out = {}
    for key, condition in (("q", "q_learning"), ("lstd", "q_lstd"), ("v", "v_model_online"),
                           ("q_without_noise", "q_learning_no_process_noise")):
        if condition not in records.conditions:
            continue
        block = {}
        for name in ("pi_steps_to_5pct", "seconds_to_5pct", "final_gain_error"):
            values = records.metric(condition, name)
            finite = values[np.isfinite(values)]
            block[name] = {**mean_ci(values), "median": float(np.median(finite)) if finite.size else None,
                           "reached": f"{finite.size}/{values.size}"}
        out[key] = block
    return out


def figure_cost(records: Records, out_dir):
    return [learning_curves(records, "cost_per_second", out_dir / "fig4_cost_first_trial.png", logy=True,
                            title="001 Fig. 4: one-step cost over the first learning trial",
                            xlabel="time (s)", ylabel="one-step cost (1 s means)")]


def figure_gain(records: Records, out_dir):
    return [learning_curves(records, "gain_error", out_dir / "gain_error_per_iteration.png", logy=True,
                            hline=GAIN_TOLERANCE, title="Gain error per policy-iteration step",
                            xlabel="policy-iteration step", ylabel="‖K − K_opt‖ / ‖K_opt‖")]


def _of(fraction: str) -> str:
    """A claim's "k/n" as prose: "k of n"."""
    return fraction.replace("/", " of ")


def _percent(value: float) -> str:
    return f"{100 * value:.1f} %" if value < 0.1 else f"{100 * value:.0f} %"


def readme_paragraph(metrics: dict) -> str:
    """README's paragraph on 001 Fig. 4, every number read from ``metrics``."""
    claims = {c["id"]: c for c in metrics["claims"]}
    held, total = sum(c["holds"] for c in metrics["claims"]), len(metrics["claims"])
    block, runs = metrics["metrics"], metrics["runs"]["per_condition"]
    q, lstd, quiet, v, offline, unstable = (claims[k]["measured"] for k in (
        "q_one_shot", "q_lstd_one_shot", "q_one_shot_without_process_noise", "v_one_shot", "offline_from_identity",
        "q_needs_stabilising_policy"))
    tolerance = f"{100 * GAIN_TOLERANCE:g} %"

    def one_shot(m: dict, paper: str = "") -> str:
        """"one-shot in k of n runs", with the median time to the tolerance where most runs got there."""
        text = f"one-shot in {_of(m['seeds_one_shot'])} runs"
        k, n = map(int, m["seeds_one_shot"].split("/"))
        if m["median_seconds_to_5pct"] is not None and 2 * k > n:
            text += (f" (within {tolerance} of the optimal gain after a median {m['median_seconds_to_5pct']:g} s, "
                     f"{m['median_pi_steps_to_5pct']:g} policy-iteration steps{paper})")
        return text

    def failures(condition: str) -> str:
        fell, rails = (round(block[condition][k]["mean"] * runs[condition]) for k in ("pole_fell", "left_rails"))
        return f"the pole fell in {fell}, the cart left the rails in {rails}"

    q_claims = [claims[k]["holds"] for k in ("q_one_shot", "q_lstd_one_shot")]
    q_verdict = ("both claims hold" if all(q_claims) else "both claims fail" if not any(q_claims)
                 else f"the {'RLS' if q_claims[0] else 'LSTD-Q'} claim holds")
    return (
        f"**`cartpole-lqr`** (001 Fig. 4): K_demo and f_demo from a {DEMO_SECONDS:g} s demonstration by a modelled "
        f"human (K_demo {_percent(block['q_learning']['demo_gain_error']['mean'])} from the optimal gain), then one "
        f"{metrics['scale']['trial_seconds']:g} s trial of Q-learning (Bradtke's RLS and LSTD-Q), model-based "
        f"V-learning and off-line policy iteration from H = I, under an unmeasured {PROCESS_NOISE_N:g} N random force "
        f"on the cart, {max(runs.values())} runs each; {held} of its {total} claims "
        f"{'holds' if held == 1 else 'hold'}. "
        f"Model-based V-learning is {one_shot(v, '; 001: about 12 steps in 120 s')} and ends "
        f"{_percent(v['median_final_gain_error'])} from the optimal gain (median). Off-line policy iteration from "
        f"H = I on f_demo, with no stabilising policy, comes within {tolerance} in "
        f"{_of(offline['seeds_below_5pct'])} runs ({_percent(offline['median_gain_error'])}, median). Under the "
        f"force Q-learning with RLS is {one_shot(q)} (the trial failed in {_of(q['seeds_dropped'])}: "
        f"{failures('q_learning')}; median final gain error {_percent(q['median_final_gain_error'])}) and with "
        f"LSTD-Q {one_shot(lstd)} (failed in {_of(lstd['seeds_dropped'])}; median gain error "
        f"{_percent(lstd['median_min_gain_error'])} at its closest, {_percent(lstd['median_final_gain_error'])} at "
        f"the end): {q_verdict}. With the force switched off RLS is {one_shot(quiet)}, so its failure is the "
        f"estimator's bias under process noise (`cartpole-q-noise`). From a non-stabilising gain (closed-loop "
        f"spectral radius {unstable['min_initial_radius']:.3f} or more) Q-learning fails in "
        f"{_of(unstable['seeds_dropped'])} runs ({failures('q_from_unstable')}) after a median "
        f"{unstable['median_seconds_balanced']:.1f} s, as 001 says it must without a stabilising initial policy."
    )

EXPERIMENT = Experiment(
    name="cartpole-lqr",
    figure="001 Fig. 4 (cart-pole LQR from demonstration, §2.2)",
    description=(
        "A 30 s demonstration by a modelled human (an LQR for a gentler cost, 70 % from the optimal gain) "
        "gives K_demo and f_demo; Q-learning (RLS or LSTD-Q) and model-based V-learning then learn online in "
        "one 150 s trial of the cart-pole with an unmeasured 0.2 N random force on the cart. Gain errors are "
        "against the Riccati gain of the MJCF linearisation."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=3, params={"trial_seconds": 150.0}),
        "full": Scale("full", seeds=10, params={"trial_seconds": 150.0}),
    },
    run=run,
    figures=(figure_cost, figure_gain),
    claims=(q_one_shot, q_lstd_one_shot, q_one_shot_without_process_noise, v_one_shot, offline_from_identity,
            q_needs_stabilising_policy),
    aggregates=aggregates,
    summary=readme_paragraph,
    # Deterministic given seed and versions; the learners' least-squares solves are the most
    # round-off-sensitive step, and 1e-6 relative still flags any change of behaviour.
    golden=GoldenTolerance(atol=1e-12, rtol=1e-6, why="deterministic; LSQ round-off only"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
