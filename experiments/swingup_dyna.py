"""Pendulum swing-up by DYNA-CTD: CTD plus five mental trials in the learned model after every
real trial (001 §2.1.2, Figure 3).

The learner is swingup-ctd's (RFWR value function, model and actor; 60 s trials from hanging;
T_up per real trial); after each real trial it runs five 60 s "mental trials" in which its
learned model replaces the pendulum, with the same value-function and actor updates
(``lab.learners.ctd.dyna.mental_trial``; the model does not learn from its own predictions).

Conditions: 001's ``scratch`` and ``primed_model`` (the model primed from the five teacher
demonstrations), and ``ctd_scratch``, plain CTD from scratch with the same seeds, so that the
claim "learning from scratch is significantly faster than in Figure 2" is decided inside this
experiment (it equals swingup-ctd's ``scratch`` run for run, at this experiment's trial count).
Trial counts are compared in real trials; a mental trial costs no interaction with the world.
Each condition is run again with the critic before issue 38 (``<name>_one_fit``, as in
swingup-ctd); the claims read 001's conditions.
"""

from __future__ import annotations

import sys

from lab.harness import Condition, Experiment, Records, Scale, claim
from lab.harness.experiment import verdict_counts
from lab.harness.readme import and_list, number_word
from lab.harness.stats import compare_median_to, compare_medians, median_ci
from lab_experiments._swingup import (GOLDEN, GOOD_TIME_UP, LEARNING_RUNS, MENTAL_TRIALS, N_DEMONSTRATIONS,
                                      TRIAL_SECONDS, critic_figure, make_run, one_fit_conditions, one_fit_sentence,
                                      time_up_figure)

run = make_run()


PAPER_CONDITIONS = (
    Condition("scratch", {"prime_model": False, "mental_trials": MENTAL_TRIALS}),
    Condition("primed_model", {"prime_model": True, "mental_trials": MENTAL_TRIALS}),
    Condition("ctd_scratch", {"prime_model": False, "mental_trials": 0}),
)
CONDITIONS = PAPER_CONDITIONS + one_fit_conditions(PAPER_CONDITIONS)


@claim("dyna_primed_model_2_3_trials",
       "With DYNA and the model primed from the demonstration, a good swing-up with stable balancing "
       "takes about 2-3 trials (001 Fig. 3 b)",
       expected="two-sided 95 % order-statistic interval of the median of primed_model's trials_to_45s (good: 3 "
                "consecutive real trials averaging T_up > 45 s; a run never good ranks above every run that is) "
                "below 3.5, i.e. 'at most 3' for a whole number of trials (level 5 %)")
def primed_model_2_3_trials(records: Records):
    trials = records.metric("primed_model", "trials_to_45s")
    return compare_median_to(trials, 3.5, claim="less"), median_ci(trials)


@claim("dyna_scratch_faster_than_ctd",
       "DYNA-CTD from scratch needs fewer real trials than CTD from scratch (001: 'also learning from scratch "
       "is significantly faster than in Figure 2')",
       expected="two-sided 95 % interval of median(scratch trials_to_45s) - median(ctd_scratch's), in real trials, "
                "below 0 (each median's 97.5 % order-statistic interval, Bonferroni; a run that never gets there "
                "within the scale's trials ranks above every run that does; level 5 %)")
def scratch_faster(records: Records):
    dyna, ctd = (records.metric(c, "trials_to_45s") for c in ("scratch", "ctd_scratch"))
    return compare_medians(dyna, ctd, claim="less"), {"scratch": median_ci(dyna), "ctd_scratch": median_ci(ctd)}


figure_time_up = time_up_figure("fig3_time_up.png", "001 Fig. 3: DYNA-CTD swing-up, T_up per real 60 s trial",
                                xlabel="real trial", conditions=PAPER_CONDITIONS)
figure_time_up_one_fit = time_up_figure("fig3_time_up_one_fit.png",
                                        "001 Fig. 3 with the critic before issue 38 (one λ-return fit per trial)",
                                        xlabel="real trial", conditions=one_fit_conditions(PAPER_CONDITIONS))


def readme_paragraph(metrics: dict) -> str:
    """README's swingup-dyna paragraph, every number read from ``metrics`` (metrics.json)."""
    claims = {c["id"]: c for c in metrics["claims"]}
    counts, total = verdict_counts(metrics["claims"]), len(claims)
    held = counts["holds"]
    runs, trials = metrics["runs"]["per_condition"], int(metrics["scale"]["trials"])
    reached = {c: metrics["metrics"][c]["trials_to_45s"]["finite"] for c in runs}
    named = {"dyna_primed_model_2_3_trials": "a primed model's 2-3 trials",
             "dyna_scratch_faster_than_ctd": "DYNA from scratch being faster than CTD"}

    def which(verdict: str) -> str:
        return and_list([named.get(i, f"`{i}`") for i, c in claims.items() if c["verdict"] == verdict])

    if held == total:
        verdict = f"{'both' if total == 2 else 'all'} DYNA claims hold"
    elif held == 0:
        verdict = f"{'neither' if total == 2 else 'no'} DYNA claim holds"
    else:
        verdict = f"{number_word(held)} of the {number_word(total)} DYNA claims {'holds' if held == 1 else 'hold'}"
    if counts["undecided"]:  # say which claim has which verdict
        groups = [(v, counts[v], word) for v, word in (("holds", ("holds", "hold")), ("fails", ("fails", "fail")),
                                                       ("undecided", ("is undecided", "are undecided")))]
        verdict += " (" + "; ".join(f"{which(v)} {word[0] if k == 1 else word[1]}" for v, k, word in groups if k) + ")"
    elif 0 < held < total:
        verdict += f" ({which('holds')})"
    return (
        f"**`swingup-dyna`** ({metrics['figure']}): the learner of `swingup-ctd` with DYNA's {number_word(MENTAL_TRIALS)} "
        f"mental trials in its learned model after every real trial, from scratch or with the model primed from the "
        f"teacher's {number_word(N_DEMONSTRATIONS)} demonstrations, and plain CTD from scratch beside them on the same "
        f"seeds. "
        f"With DYNA, {reached['primed_model']} of {runs['primed_model']} runs with a primed model and "
        f"{reached['scratch']} of {runs['scratch']} from scratch reach {GOOD_TIME_UP:.0f} s within {trials} real "
        f"trials ({reached['ctd_scratch']} of {runs['ctd_scratch']} with plain CTD), where 001 needs about 2-3 trials "
        f"with a primed model; {verdict}. These counts and `swingup-ctd`'s are fragile: issue 13's recompute, with "
        f"code that rounds differently only in the last bits, moved several of them while every condition's mean T_up "
        f"stayed inside its earlier 95 % CI." + one_fit_sentence(metrics, PAPER_CONDITIONS)
    )


EXPERIMENT = Experiment(
    name="swingup-dyna",
    figure="001 Fig. 3",
    description=(
        "Pendulum swing-up learned by DYNA-CTD: the CTD learner of swingup-ctd plus five mental trials in "
        "its learned RFWR model after every real trial, from scratch or with the model primed from the "
        "teacher's five demonstrations; plain CTD from scratch runs beside them for comparison."
    ),
    conditions=CONDITIONS,
    scales={
        # quick: 3 real trials, the least in which trials_to_45s can be reached
        "quick": Scale("quick", seeds=1, params={"trials": 3, "trial_seconds": TRIAL_SECONDS}),
        "full": Scale("full", seeds=LEARNING_RUNS, params={"trials": 10, "trial_seconds": TRIAL_SECONDS}),
    },
    run=run,
    figures=(figure_time_up, figure_time_up_one_fit, critic_figure),
    claims=(primed_model_2_3_trials, scratch_faster),
    summary=readme_paragraph,
    golden=GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
