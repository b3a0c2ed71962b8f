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

from lab.harness import Condition, Experiment, Records, Scale, claim, mean_ci
from lab.harness.plots import learning_curves
from lab.harness.readme import claims_tally
from lab.harness.stats import all_of, compare_rate, observed
from lab_experiments._cartpole import (DEMO_SECONDS, GAIN_TOLERANCE, LEARNING_TRIAL_GOLDEN, PROCESS_NOISE_N,
                                       learning_trial, one_shot_runs)

SUCCESS_FRACTION = 0.9  # a claim over seeds holds in at least 90 % of them
RATE_RULE = (f"the share of seeds above {SUCCESS_FRACTION:g} ('in >= {SUCCESS_FRACTION:.0%} of seeds'): its "
             "two-sided 95 % Clopper-Pearson interval wholly above (level 5 %; wholly below: fails)")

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


def _one_shot(records: Records, condition: str):
    dropped = records.metric(condition, "dropped")
    steps = records.metric(condition, "pi_steps_to_5pct")
    final = records.metric(condition, "final_gain_error")
    ok = one_shot_runs(records, condition)
    seconds = records.metric(condition, "seconds_to_5pct")
    return compare_rate(int(ok.sum()), int(ok.size), SUCCESS_FRACTION, claim="greater"), {
        "seeds_one_shot": f"{int(ok.sum())}/{ok.size}",
        "seeds_dropped": f"{int(dropped.sum())}/{dropped.size}",
        "seeds_pole_fell": f"{int(records.metric(condition, 'pole_fell').sum())}/{dropped.size}",
        "median_final_gain_error": float(np.median(final)),
        "median_pi_steps_to_5pct": float(np.nanmedian(steps)) if np.any(np.isfinite(steps)) else None,
        "median_seconds_to_5pct": float(np.nanmedian(seconds)) if np.any(np.isfinite(seconds)) else None,
        "median_min_gain_error": float(np.median(records.metric(condition, "min_gain_error"))),
    }


ONE_SHOT_EXPECTED = ("seeds one-shot (no failure: pole past 12 deg or cart off the rails; gain error below 5 % and "
                     "still below it at the end; 001: about 12 policy-iteration steps in 120 s): " + RATE_RULE)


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
       expected="001: qualitatively indistinguishable from Figure 4; the same rule as q_one_shot: " + ONE_SHOT_EXPECTED)
def v_one_shot(records):
    return _one_shot(records, "v_model_online")


@claim("offline_from_identity", "Off-line policy iteration from H = I on f_demo reaches the optimal gain with no "
       "stabilising initial policy", expected="seeds with off-line gain error below 5 %: " + RATE_RULE)
def offline_from_identity(records):
    errors = records.metric("v_model_offline", "offline_gain_error")
    ok = errors < GAIN_TOLERANCE
    return compare_rate(int(ok.sum()), int(ok.size), SUCCESS_FRACTION, claim="greater"), {
        "seeds_below_5pct": f"{int(ok.sum())}/{ok.size}",
        "median_gain_error": float(np.median(errors)),
        "median_iterations": float(np.median(records.metric("v_model_offline", "offline_iterations"))),
    }


@claim("q_needs_stabilising_policy", "Q-learning from a non-stabilising gain drops the pole or diverges",
       expected="both of: observed, the start gain unstable (closed-loop spectral radius > 1) in every seed; and "
                "seeds with a failure (pole past 12 deg or cart off the rails): " + RATE_RULE + " (001: 'cannot "
                "learn without a stabilizing initial policy')")
def q_needs_stabilising_policy(records):
    dropped = records.metric("q_from_unstable", "dropped")
    radius = records.metric("q_from_unstable", "initial_closed_loop_radius")
    unstable = int(np.sum(radius > 1))
    precondition = observed(unstable == radius.size, statistic=float(np.min(radius)),
                            test=f"start gain unstable in {unstable} of {radius.size} seeds (smallest closed-loop "
                                 f"spectral radius {np.min(radius):.4g})")
    # A start that is not unstable leaves the claim untested (undecided), whatever the failures.
    decision = precondition if precondition.verdict != "holds" else all_of({
        "start gain unstable in every seed": precondition,
        "failures": compare_rate(int(dropped.sum()), int(dropped.size), SUCCESS_FRACTION, claim="greater"),
    })
    return decision, {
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
    tally = claims_tally(metrics["claims"], owner="its", noun="claims")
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

    rls, lstd_verdict = (claims[k]["verdict"] for k in ("q_one_shot", "q_lstd_one_shot"))
    verb = {"holds": "holds", "fails": "fails", "undecided": "is undecided"}
    q_verdict = ({"holds": "both claims hold", "fails": "both claims fail",
                  "undecided": "both claims are undecided"}[rls] if rls == lstd_verdict
                 else f"the RLS claim {verb[rls]}, the LSTD-Q claim {verb[lstd_verdict]}")
    quiet_reading = {
        "holds": "so its failure is the estimator's bias under process noise (`cartpole-q-noise`)",
        "fails": "so its failure is not the process noise's alone",
        "undecided": "too few to show that it is one-shot in 90 % of runs, so whether its failure is the estimator's "
                     "bias alone is left to `cartpole-q-noise`"}[claims["q_one_shot_without_process_noise"]["verdict"]]
    unstable_reading = {
        "holds": "as 001 says it must without a stabilising initial policy",
        "fails": "not as reliably as 001 says it must without a stabilising initial policy",
        "undecided": "001's 'cannot learn without a stabilizing initial policy' is undecided at these runs (failures in "
                     "90 % of runs not shown)"}[claims["q_needs_stabilising_policy"]["verdict"]]
    return (
        f"**`cartpole-lqr`** (001 Fig. 4): K_demo and f_demo from a {DEMO_SECONDS:g} s demonstration by a modelled "
        f"human (K_demo {_percent(block['q_learning']['demo_gain_error']['mean'])} from the optimal gain), then one "
        f"{metrics['scale']['trial_seconds']:g} s trial of Q-learning (Bradtke's RLS and LSTD-Q), model-based "
        f"V-learning and off-line policy iteration from H = I, under an unmeasured {PROCESS_NOISE_N:g} N random force "
        f"on the cart, {max(runs.values())} runs each; {tally}. "
        f"Model-based V-learning is {one_shot(v, '; 001: about 12 steps in 120 s')} and ends "
        f"{_percent(v['median_final_gain_error'])} from the optimal gain (median). Off-line policy iteration from "
        f"H = I on f_demo, with no stabilising policy, comes within {tolerance} in "
        f"{_of(offline['seeds_below_5pct'])} runs ({_percent(offline['median_gain_error'])}, median). Under the "
        f"force Q-learning with RLS is {one_shot(q)} (the trial failed in {_of(q['seeds_dropped'])}: "
        f"{failures('q_learning')}; median final gain error {_percent(q['median_final_gain_error'])}) and with "
        f"LSTD-Q {one_shot(lstd)} (failed in {_of(lstd['seeds_dropped'])}; median gain error "
        f"{_percent(lstd['median_min_gain_error'])} at its closest, {_percent(lstd['median_final_gain_error'])} at "
        f"the end): {q_verdict}. With the force switched off RLS is {one_shot(quiet)}, {quiet_reading}. From a "
        f"non-stabilising gain (closed-loop spectral radius {unstable['min_initial_radius']:.3f} or more) Q-learning "
        f"fails in {_of(unstable['seeds_dropped'])} runs ({failures('q_from_unstable')}) after a median "
        f"{unstable['median_seconds_balanced']:.1f} s: {unstable_reading}."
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
        # 40 seeds (issue 40): "in >= 90 % of seeds" needs at least 36 of 36 to be shown by Clopper-Pearson's
        # 95 % interval; 10 of 10 leave it undecided whatever happens.
        "full": Scale("full", seeds=40, params={"trial_seconds": 150.0}),
    },
    run=learning_trial,
    figures=(figure_cost, figure_gain),
    claims=(q_one_shot, q_lstd_one_shot, q_one_shot_without_process_noise, v_one_shot, offline_from_identity,
            q_needs_stabilising_policy),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=LEARNING_TRIAL_GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
