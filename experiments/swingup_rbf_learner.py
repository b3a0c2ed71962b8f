"""001's priming and DYNA conditions with the swing-up learner that learns here (a lab
extension of 001 Figs 2 and 3, reported apart from the reproduction).

``swingup-ablation`` found that 001's learner (RFWR value function, RFWR model, RFWR actor)
learns slowly from scratch, and that Doya's (2000) linear RBF critic with the value-gradient
policy learns fast with the learned RFWR model kept (2 of 3 runs at T_up > 45 s by trial 6).
This experiment asks 001's questions of that learner instead: does a model primed from the
teacher's demonstrations speed up CTD (001: no), does DYNA's five mental trials per real
trial speed it up (001: yes), and does DYNA with a primed model need only 2-3 trials (001: yes)?

Conditions (all: RBF critic, learned RFWR model, value-gradient control; no actor acts, so
there is nothing to prime but the model): ``ctd_scratch``, ``ctd_primed_model``,
``dyna_scratch``, ``dyna_primed_model``. 60 s trials from hanging; the seeds of swingup-ctd.
No claims are computed here: 001's claims belong to its learner, in swingup-ctd and
swingup-dyna; the trials to 45 s of each condition are in metrics.json.
"""

from __future__ import annotations

import sys

from lab.harness import Condition, Experiment, Scale
from lab_experiments._swingup import (GOLDEN, GOOD_TIME_UP, LEARNING_RUNS, MENTAL_TRIALS, TRIAL_SECONDS, critic_figure,
                                      make_run, time_up_figure)

LEARNER = {"critic": "rbf", "model": "rfwr", "control": "value_gradient"}  # swingup-ablation's rbf_value_gradient

run = make_run(**LEARNER)


CONDITIONS = (
    Condition("ctd_scratch", {"prime_model": False, "mental_trials": 0}),
    Condition("ctd_primed_model", {"prime_model": True, "mental_trials": 0}),
    Condition("dyna_scratch", {"prime_model": False, "mental_trials": MENTAL_TRIALS}),
    Condition("dyna_primed_model", {"prime_model": True, "mental_trials": MENTAL_TRIALS}),
)


figure_time_up = time_up_figure("rbf_learner_time_up.png", "RBF critic + value-gradient policy: priming and DYNA",
                                xlabel="real trial")


# each condition as the paragraph names it: (method, start)
_NAMES = {"dyna_primed_model": ("DYNA", "with a primed model"), "dyna_scratch": ("DYNA", "from scratch"),
          "ctd_scratch": ("CTD", "from scratch"), "ctd_primed_model": ("CTD", "with a primed model")}


def _group_name(conditions: list[str]) -> str:
    """Conditions that reach 45 s equally often, named together: "DYNA and CTD from scratch"."""
    methods, starts = zip(*(_NAMES[c] for c in conditions))
    if len(conditions) == 1:
        return f"{methods[0]} {starts[0]}"
    if len(set(starts)) == 1:
        return f"{', '.join(methods[:-1])} and {methods[-1]} {starts[0]}"
    if len(set(methods)) == 1:
        return f"{methods[0]} {', '.join(starts[:-1])} and {starts[-1]}"
    names = [f"{m} {s}" for m, s in zip(methods, starts)]
    return f"{', '.join(names[:-1])} and {names[-1]}"


def readme_paragraph(metrics: dict) -> str:
    """README's swingup-rbf-learner paragraph, every number read from ``metrics`` (metrics.json)."""
    runs, trials = metrics["runs"]["per_condition"], int(metrics["scale"]["trials"])
    reached = {c: metrics["metrics"][c]["trials_to_45s"]["finite"] for c in _NAMES}
    n = min(runs.values())
    groups: dict[int, list[str]] = {}
    for c in sorted(_NAMES, key=lambda c: -reached[c]):  # stable: _NAMES's order among equals
        groups.setdefault(reached[c], []).append(c)
    told = []
    for k, conditions in groups.items():
        each = " each" if len(conditions) > 1 and k else ""
        count = "in none" if not k else f"in {k} of {n} runs" if not told else f"in {k}"
        verb = "" if told else (" reach" if len(conditions) > 1 else " reaches") + f" {GOOD_TIME_UP:.0f} s"
        told.append(f"{_group_name(conditions)}{verb} {count}{each}")
    ordering = told[0] if len(told) == 1 else ", ".join(told[:-1]) + ("," if len(told) > 2 else "") + " and " + told[-1]
    others = [reached[c] for c in _NAMES if c != "dyna_primed_model"]
    dyna_best = reached["dyna_primed_model"] > max(others)
    if dyna_best and reached["dyna_scratch"] > reached["ctd_scratch"] >= reached["ctd_primed_model"]:
        appears = "001's ordering appears"
    elif reached["dyna_primed_model"] >= max(others) and reached["dyna_scratch"] >= reached["ctd_scratch"]:
        appears = "001's ordering appears weakly"
    else:
        appears = "001's ordering does not appear"
    return (
        f"**`swingup-rbf-learner`** (a {metrics['figure']}): 001's priming and DYNA conditions asked of the learner "
        f"that learns in `swingup-ablation` (RBF critic, learned model, value-gradient policy), CTD and DYNA-CTD each "
        f"from scratch and with the model primed ({n} runs of {trials} real trials per condition). {appears}: "
        f"{ordering}."
    )


EXPERIMENT = Experiment(
    name="swingup-rbf-learner",
    figure="lab extension of 001 Figs 2-3",
    description=(
        "001's priming and DYNA conditions asked of the swing-up learner that learns in swingup-ablation "
        "(Doya's RBF critic, the learned RFWR model, value-gradient control): CTD and DYNA-CTD, each from "
        "scratch and with the model primed from the teacher's five demonstrations."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=1, params={"trials": 2, "trial_seconds": 20.0}),
        # 001's 10 runs (5 until issue 38) of 12 real trials: this learner reaches 45 s by trial ~6
        # from scratch, so 12 trials show whether priming or DYNA bring that forward
        "full": Scale("full", seeds=LEARNING_RUNS, params={"trials": 12, "trial_seconds": TRIAL_SECONDS}),
    },
    run=run,
    figures=(figure_time_up, critic_figure),
    summary=readme_paragraph,
    golden=GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
