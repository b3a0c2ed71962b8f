"""Pendulum swing-up by CTD V-learning, from scratch and primed by a demonstration (001 §2.1.1,
Figure 2).

Every learning run is one CTD agent (``lab_experiments._swingup.swingup_agent``): Doya's (2000)
continuous-time TD with an RFWR value function, an RFWR model of the dynamics and an RFWR
actor that learns the value-gradient action and acts (001: "we used the optimal action
suggested by CTD to learn a model of the policy"). It learns trial by trial, 60 s trials from
hanging, and T_up is the time the pendulum spends with θ ∈ [−π/2, π/2] in each trial. Priming
is one pass of supervised learning over the teacher's five demonstrations (CasADi swing-up,
``lab.domains.pendulum.experts``): the actor on (θ, θ̇) → τ, the model on (θ, θ̇, τ) → (θ̇, θ̈).

Conditions (001's a-d): ``scratch``, ``primed_actor``, ``primed_model``, ``primed_actor_model``.
001 also primed the value function ("qualitatively the same"); that condition is not run here.
Each is run again with the critic before issue 38 (``<name>_one_fit``: one λ-return fit per
trial, where 001's learner now replays the last trials' λ-returns, ``_swingup.RFWR_CRITIC``) on
the same seeds, so the change shows side by side; the claims read 001's four.

Choices where 001 is silent (ours): a run "reaches" good performance at the first trial of
the first window of 3 consecutive trials whose mean T_up exceeds 45 s (``trials_to_45s``,
``lab_experiments._swingup.trials_to_reach``; ``inf``, i.e. not reached, if none does within the
scale's trials: one lucky trial is not learning); medians of it carry distribution-free order-statistic intervals (95 % at 10
runs, ``[min, max]`` below 6); the curves are smoothed by a trailing mean over 3 trials
("smoothed learning curves") with t intervals over runs.
"""

from __future__ import annotations

import sys

import numpy as np
from scipy import stats

from lab.harness import Condition, Experiment, Records, Scale, claim, mean_ci
from lab.harness.experiment import verdict_counts
from lab.harness.readme import and_list, number_word
from lab.harness.stats import compare_means, compare_medians, equivalent_medians, median_ci
from lab.harness.plots import learning_curves
from lab_experiments._swingup import (EARLY_TRIALS, FINAL_TRIALS, GOLDEN, GOOD_TIME_UP, N_DEMONSTRATIONS, ONE_FIT,
                                      critic_figure, make_run, one_fit_conditions, one_fit_sentence,
                                      time_up_figure)

run = make_run()


PAPER_CONDITIONS = (
    Condition("scratch", {"prime_actor": False, "prime_model": False}),
    Condition("primed_actor", {"prime_actor": True, "prime_model": False}),
    Condition("primed_model", {"prime_actor": False, "prime_model": True}),
    Condition("primed_actor_model", {"prime_actor": True, "prime_model": True}),
)
CONDITIONS = PAPER_CONDITIONS + one_fit_conditions(PAPER_CONDITIONS)


# "The same" number of trials, within: 001 reads "the same" off averaged curves of 10 runs; a
# smaller difference is inside its 3-trial criterion and the curves' 3-trial smoothing.
SWING_MARGIN = 5


@claim("ctd_primed_model_no_speedup",
       "Priming the model from the demonstration does not speed up CTD learning (001 Fig. 2, a vs c)",
       expected=f"non-inferiority: two-sided 95 % interval of median(primed_model trials_to_45s) - median(scratch's) "
                f"above -{SWING_MARGIN} trials (each median's 97.5 % order-statistic interval, Bonferroni; a run "
                f"never reaching 45 s ranks above every run that does; level 5 %). {SWING_MARGIN} trials: 001 reads "
                "'the same' off averaged curves of 10 runs; a smaller difference is inside its 3-trial criterion "
                "and the curves' 3-trial smoothing")
def primed_model_no_speedup(records: Records):
    scratch, primed = (records.metric(c, "trials_to_45s") for c in ("scratch", "primed_model"))
    decision = compare_medians(primed, scratch, claim="greater", threshold=-SWING_MARGIN)
    return decision, {"scratch": median_ci(scratch), "primed_model": median_ci(primed)}


@claim("ctd_primed_actor_early_boost",
       "Priming the actor raises the initial performance: it knows right away how to pump (001 Fig. 2, a vs b)",
       expected=f"two-sided 95 % Welch interval of mean T_up over the first {EARLY_TRIALS} trials, primed_actor - "
                "scratch, above 0 (level 5 %)")
def primed_actor_early_boost(records: Records):
    scratch, primed = records.metric("scratch", "early_time_up"), records.metric("primed_actor", "early_time_up")
    decision = compare_means(primed, scratch, claim="greater")
    return decision, {"scratch_mean_s": float(np.mean(scratch)), "primed_actor_mean_s": float(np.mean(primed))}


@claim("ctd_primed_actor_same_finish",
       "With a primed actor, learning to balance takes as many trials as from scratch (001 Fig. 2, a vs b)",
       expected=f"equivalence (two one-sided tests at 5 %): the 90 % interval of median(primed_actor trials_to_45s) "
                f"- median(scratch's) inside ±{SWING_MARGIN} trials (each median's 95 % order-statistic interval, "
                f"Bonferroni; a run never reaching 45 s ranks above every run that does). {SWING_MARGIN} trials: as "
                "for ctd_primed_model_no_speedup")
def primed_actor_same_finish(records: Records):
    scratch, primed = (records.metric(c, "trials_to_45s") for c in ("scratch", "primed_actor"))
    decision = equivalent_medians(primed, scratch, margin=SWING_MARGIN)
    return decision, {"scratch": median_ci(scratch), "primed_actor": median_ci(primed)}


def aggregates(records: Records) -> dict:
    """The critic against V* per condition (``_critic_diagnostics``): the fraction of the task's
    region its trusted fields cover and its error there, over the first ``EARLY_TRIALS`` and the
    last trials, with 95 % t intervals over runs; and, for the hypothesis that priming lowers the
    finish by narrowing exploration, each primed condition's mean coverage minus scratch's with
    the same critic (``scratch`` or ``scratch_one_fit``; Welch 95 % interval)."""
    names = ("critic_coverage_grid", "critic_error_grid", "critic_error_visited")
    table = {c: {f"{n}_{when}": mean_ci(records.metric(c, f"{n}_{when}")) for n in names for when in ("early", "final")}
             for c in records.conditions}
    narrowing = {}
    for c in records.conditions:
        reference = "scratch" + ONE_FIT if c.endswith(ONE_FIT) else "scratch"
        if c == reference or reference not in records.conditions or len(records.metric(c, "critic_coverage_grid_early")) < 2:
            continue
        for when in ("early", "final"):
            primed, scratch = (records.metric(k, f"critic_coverage_grid_{when}") for k in (c, reference))
            interval = stats.ttest_ind(primed, scratch, equal_var=False).confidence_interval()
            narrowing.setdefault(c, {})[when] = {"difference": float(np.mean(primed) - np.mean(scratch)),
                                                 "ci_low": float(interval.low), "ci_high": float(interval.high)}
    return {"critic": table, "coverage_grid_minus_scratch": narrowing}


figure_time_up = time_up_figure("fig2_time_up.png", "001 Fig. 2: CTD swing-up, T_up per 60 s trial",
                                conditions=PAPER_CONDITIONS)
figure_time_up_one_fit = time_up_figure("fig2_time_up_one_fit.png",
                                        "001 Fig. 2 with the critic before issue 38 (one λ-return fit per trial)",
                                        conditions=one_fit_conditions(PAPER_CONDITIONS))


def figure_td_error(records: Records, out_dir):
    return [learning_curves(records, "mean_abs_td", out_dir / "td_error.png", logy=True,
                            title="CTD swing-up: mean |TD error| per trial", ylabel="mean |δ| (1/s)")]


_ORDINALS = ("first", "second", "third", "fourth", "fifth")


def _p(p: float) -> str:
    return "Welch's p < 0.0001" if p < 1e-4 else f"Welch's p = {p:.1g}"


def _unbounded(decision: dict | None) -> bool:
    """Whether a decision's interval is open on a side (runs that never reached 45 s; metrics.json
    writes an infinite bound as null)."""
    interval = (decision or {}).get("interval") or (None, None)
    return any(v is None or not np.isfinite(v) for v in interval)


def readme_paragraph(metrics: dict) -> str:
    """README's swingup-ctd paragraph, every number read from ``metrics`` (metrics.json)."""
    claims = {c["id"]: c for c in metrics["claims"]}
    order = ("ctd_primed_actor_early_boost", "ctd_primed_model_no_speedup", "ctd_primed_actor_same_finish")
    verdicts = {i: claims[i]["verdict"] for i in order}
    counts, total = verdict_counts([claims[i] for i in order]), len(order)
    held = counts["holds"]
    runs, trials = metrics["runs"]["per_condition"], int(metrics["scale"]["trials"])
    block = metrics["metrics"]
    reached = {c: block[c]["trials_to_45s"]["finite"] for c in runs}
    n, good = min(runs.values()), f"T_up > {GOOD_TIME_UP:.0f} s"
    boost, boost_test = claims["ctd_primed_actor_early_boost"]["measured"], claims["ctd_primed_actor_early_boost"]["decision"]
    early = (f"T_up over trials 1-{EARLY_TRIALS}: {boost['primed_actor_mean_s']:.1f} s against "
             f"{boost['scratch_mean_s']:.1f} s from scratch, "
             f"{_p(boost_test['p_value']) if boost_test else 'no test computable'}")
    final = (f"T_up over trials {trials - FINAL_TRIALS + 1}-{trials} "
             f"{block['primed_actor']['final_time_up']['mean']:.0f} s against "
             f"{block['scratch']['final_time_up']['mean']:.0f} s")
    actor, scratch, model = reached["primed_actor"], reached["scratch"], reached["primed_model"]
    against = f"against {scratch} of {runs['scratch']} from scratch"
    model_runs = f"{model} of {runs['primed_model']} primed-model runs reach {good}, {against}"
    actor_runs = f"{actor} of {runs['primed_actor']} primed-actor runs reach {good}, {against}"
    named = {  # each claim as the paragraph names it when it holds
        "ctd_primed_actor_early_boost": f"the primed actor's early boost ({early})",
        "ctd_primed_model_no_speedup": "a primed model giving no speed-up",
        "ctd_primed_actor_same_finish": (f"a primed actor learning to balance as soon as scratch ({actor} of "
                                         f"{runs['primed_actor']} runs reach {good}, {against})"),
    }
    why_not = {  # why it fails when it does
        "ctd_primed_actor_early_boost": f"the primed actor starts no better ({early})",
        "ctd_primed_model_no_speedup": (f"a primed model reaches {good} more than {SWING_MARGIN} trials sooner "
                                        f"({model} of {runs['primed_model']}, {against})"),
        "ctd_primed_actor_same_finish": (
            (f"primed-actor runs never reach {good}" if actor == 0 else
             f"primed-actor runs do not reach {good} within {SWING_MARGIN} trials of scratch runs")
            + f" ({actor} of {runs['primed_actor']}, {against}; {final})"),
    }

    def open_reason(i: str) -> str:
        """Why the data leave a trials claim undecided."""
        if _unbounded(claims[i]["decision"]):
            return "the runs that never get there leave the interval of the medians' difference unbounded"
        low, high = claims[i]["decision"]["interval"]
        return f"the interval of the medians' difference, {low:+.0f} to {high:+.0f} trials, straddles the margin"

    undecided = {  # and what is undecided when the data cannot tell
        "ctd_primed_actor_early_boost": f"whether priming the actor raises the initial performance ({early})",
        "ctd_primed_model_no_speedup": (f"whether a primed model gives no speed-up ({model_runs}: "
                                        f"{open_reason('ctd_primed_model_no_speedup')})"),
        "ctd_primed_actor_same_finish": (f"whether a primed actor learns to balance as soon as scratch ({actor_runs}, "
                                         f"{final}: {open_reason('ctd_primed_actor_same_finish')})"),
    }
    holding = [named[i] for i in order if verdicts[i] == "holds"]
    failing = [why_not[i] for i in order if verdicts[i] == "fails"]
    open_ = [undecided[i] for i in order if verdicts[i] == "undecided"]
    if not failing and not open_:
        verdict = f"all {number_word(total)} CTD claims hold: {and_list(holding)}"
    elif not open_:
        if not holding:
            verdict = f"none of the {number_word(total)} CTD claims holds, because {'; and because '.join(failing)}"
        else:
            rest = f"the {_ORDINALS[held]} does not" if len(failing) == 1 else "the others do not"
            verdict = (f"{number_word(held)} of the {number_word(total)} CTD claims "
                       f"{'holds' if held == 1 else 'hold'}: {and_list(holding)}; {rest}, because "
                       f"{'; and because '.join(failing)}")
    else:
        k = len(open_)
        parts = [f"{number_word(held)} of the {number_word(total)} CTD claims {'holds' if held == 1 else 'hold'}, "
                 f"{and_list(holding)}" if holding else f"none of the {number_word(total)} CTD claims holds"]
        if failing:
            parts.append(f"{number_word(len(failing))} {'fails' if len(failing) == 1 else 'fail'}, because "
                         f"{'; and because '.join(failing)}")
        parts.append(f"{number_word(k)} {'is' if k == 1 else 'are'} undecided: {'; and '.join(open_)}")
        verdict = "; ".join(parts)
    horizon = (
        f" The horizon is not what stops them: lengthening the runs to {trials} trials (issue 13) barely changed the "
        f"counts, which stand at {scratch} of {runs['scratch']} from scratch, {model} with a primed model, {actor} "
        f"with a primed actor and {reached['primed_actor_model']} with both primed."
        if verdicts["ctd_primed_actor_same_finish"] != "holds" else "")
    return (
        f"**`swingup-ctd`** ({metrics['figure']}): the pendulum swing-up learned by CTD with RFWR value function, "
        f"model and actor, in {metrics['scale']['trial_seconds']:.0f} s trials from hanging, from scratch or with the "
        f"actor, the model or both primed from the CasADi teacher's {number_word(N_DEMONSTRATIONS)} demonstrations. At full "
        f"scale ({n} runs per condition, {trials} trials) {verdict}.{horizon}"
        + one_fit_sentence(metrics, PAPER_CONDITIONS)
    )


EXPERIMENT = Experiment(
    name="swingup-ctd",
    figure="001 Fig. 2",
    description=(
        "Pendulum swing-up with limited torque learned by CTD (Doya's continuous-time TD) with RFWR "
        "value function, model and actor, trial by trial in 60 s trials from hanging; from scratch, or "
        "with the actor, the model, or both primed from five demonstrations of a CasADi swing-up "
        "teacher. T_up is the time spent with the pendulum in the upper half per trial; good is > 45 s."
    ),
    conditions=CONDITIONS,
    scales={
        # quick: the pipeline and the first trials (the early boost), not where learning ends
        "quick": Scale("quick", seeds=2, params={"trials": 3, "trial_seconds": 60.0}),
        # full: 001 does not state its horizon. 70 trials (50 until issue 13, cut for CPU): at 50,
        # 4 of 10 scratch and all 10 primed-actor runs had not reached T_up > 45 s, which the
        # claims read; the first 50 trials of a 70-trial run are the 50-trial run's, bit for bit.
        "full": Scale("full", seeds=10, params={"trials": 70, "trial_seconds": 60.0}),
    },
    run=run,
    figures=(figure_time_up, figure_time_up_one_fit, figure_td_error, critic_figure),
    claims=(primed_model_no_speedup, primed_actor_early_boost, primed_actor_same_finish),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
