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
from lab_experiments._swingup import GOLDEN, MENTAL_TRIALS, TRIAL_SECONDS, critic_figure, make_run, time_up_figure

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
        # 5 runs of 12 real trials (the CPU left in one session): this learner reaches 45 s by trial
        # ~6 from scratch, so 12 trials show whether priming or DYNA bring that forward
        "full": Scale("full", seeds=5, params={"trials": 12, "trial_seconds": TRIAL_SECONDS}),
    },
    run=run,
    figures=(figure_time_up, critic_figure),
    golden=GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
