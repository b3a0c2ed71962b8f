"""Issue 38's bench for the swing-up critic: what the value-gradient policy makes of each critic,
against V*, trial by trial, on development seeds of their own (a lab investigation of 001 §2.1.1).

001 learned its swing-up V-function with RFWR; with the lab's RFWR critic (trained on each
trial's λ-returns, ``lab.learners.ctd.critics.RFWRCritic``) the learner does not learn as Doya's
linear RBF critic does, yet the two critics' errors against V* on the task's grid are alike
(swingup-ablation: 0.42-0.46 against 0.37-0.43). The policy ``u = u_max tanh(B·∇V / c)`` acts on
the critic's gradient, and mostly on the sign of ∂V/∂θ̇, so this experiment measures that, on
the states each trial visited (``_critic_diagnostics.GREEDY_DIAGNOSTICS``): how often the
critic's greedy torque has the sign of V*'s, the mean torque difference (N m), and the cosine
between ∇V and ∇V*; beside the grid error and T_up.

Conditions: each critic in CTD from scratch and in DYNA with the model primed from the teacher's
demonstrations (five mental trials per real trial), all with the learned RFWR model and the
value-gradient policy acting (swingup-rbf-learner's learner, the critic swapped). Critics:
``rfwr`` (the RFWR critic before issue 38: one λ-return fit per trial), ``rbf`` (Doya's), and
issue 38's item 2 variants: ``fields`` (RFWR's local linear fields learned by Doya's TD gradient
step with traces, ``lab.learners.ctd.critics.FieldTDCritic``, at the RBF critic's η) and
``replay`` (the RFWR critic with replayed λ-returns: its fit at each trial's end runs 3 passes
over the last 6 trials, real and mental, the targets recomputed with the current V before each
pass). ``replay`` was chosen here and is 001's learner's critic since (``_swingup.RFWR_CRITIC``).
The choice is checked under 001's learner too (its RFWR actor acting, as in swingup-ctd and
swingup-dyna): ``rfwr``, ``rbf`` and ``replay`` in both protocols, ``<critic>_<protocol>_actor``.

The claims are item 1's (what separates the RBF critic from the RFWR one). Item 3's target for a
variant, against the RBF critic on these seeds, is in metrics.json's ``target`` (computed from
the runs): in DYNA primed, at least as many runs reaching T_up > 45 s within ``TARGET_TRIALS``
real trials (``trials_to_45s`` ≤ 10); from scratch in CTD, the median trials to 45 s at least
as fast (its order-statistic interval's low end at or below the RBF critic's high end:
"intervals overlapping or better"); ``target_actor`` the same with the actor acting.

Seeds: job seed k runs development seed ``DEVELOPMENT_SEED + k`` (1000, 1001, ...), never the
experiments' 0-9, so that a critic chosen here is tested on seeds it was not chosen on.
"""

from __future__ import annotations

import sys

import numpy as np

from lab.harness import Condition, Experiment, Records, Scale, claim
from lab.harness.plots import learning_curves
from lab.harness.readme import claims_tally
from lab.harness.stats import all_of, compare_means, equivalent_means, median_ci
from lab_experiments._swingup import (GOLDEN, GOOD_TIME_UP, MENTAL_TRIALS, ONE_FIT_CRITIC, RFWR_CRITIC, TRIAL_SECONDS,
                                      critic_figure, swingup_record, time_up_figure)

DEVELOPMENT_SEED = 1000  # issue 38: "development seeds only (1000+, never the experiments' 0-9)"
LEARNER = {"model": "rfwr", "control": "value_gradient"}  # swingup-rbf-learner's, the critic swapped
PROTOCOLS = {"ctd": {"prime_model": False, "mental_trials": 0},
             "dyna_primed": {"prime_model": True, "mental_trials": MENTAL_TRIALS}}
# Each critic by its swing_up agent options: the RFWR critic before issue 38 (one λ-return fit per
# trial), Doya's RBF critic, and item 2's variants.
CRITICS = {
    "rfwr": {"critic": "rfwr", "critic_options": ONE_FIT_CRITIC},
    "rbf": {"critic": "rbf"},
    "fields": {"critic": "fields"},
    # the λ-return fit over the last 6 trials (one real and its 5 mental in DYNA), 3 passes, the
    # targets recomputed with the current V before each: _swingup.RFWR_CRITIC, the variant chosen
    # here and made 001's learner's critic
    "replay": {"critic": "rfwr", "critic_options": RFWR_CRITIC},
}
# The choice checked under 001's learner itself (its actor acts, as in swingup-ctd and -dyna):
# the critics that decide it, in the same two protocols, named <critic>_<protocol>_actor.
ACTOR = "_actor"
ACTOR_CRITICS = ("rfwr", "rbf", "replay")
VARIANT_NAMES = {"fields": "RFWR's fields by the TD gradient step", "replay": "RFWR with replayed λ-returns"}
TARGET_TRIALS = 10  # issue 38's target: "reaches T_up > 45 s ... within 10 real trials"
# The grid error's margin for "alike": a tenth of its scale (the error of V = 0 on the grid is ~0.5;
# swingup-ablation's two critics differ by up to 0.08 between conditions of one critic).
GRID_ERROR_MARGIN = 0.05


def _name(critic: str, protocol: str, control: str = "") -> str:
    return f"{critic}_{protocol}{control}"


CONDITIONS = (tuple(Condition(_name(critic, protocol), {**agent, **options})
                    for protocol, options in PROTOCOLS.items() for critic, agent in CRITICS.items())
              + tuple(Condition(_name(critic, protocol, ACTOR), {**CRITICS[critic], **options, "control": "actor"})
                      for protocol, options in PROTOCOLS.items() for critic in ACTOR_CRITICS))


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    return swingup_record(DEVELOPMENT_SEED + seed, trials=scale.trials, trial_seconds=scale.trial_seconds,
                          greedy_diagnostics=True, **{**LEARNER, **condition.params})


# ---------------------------------------------------------------------------------- claims


def _rbf_against_rfwr(records: Records, metric: str, test) -> tuple:
    """``test(rbf, rfwr)`` of ``metric`` in each protocol, paired by development seed (a seed's
    conditions share its noise and start draws), all of which must hold; and per protocol the
    mean over runs of RBF's minus RFWR's."""
    pairs = {protocol: records.paired(_name("rbf", protocol), _name("rfwr", protocol), metric) for protocol in PROTOCOLS}
    return (all_of({protocol: test(*pair) for protocol, pair in pairs.items()}),
            {"rbf_minus_rfwr": {protocol: float(np.mean(np.subtract(*pair))) for protocol, pair in pairs.items()}})


@claim("variants_grid_error_alike",
       "The critics' errors against V* on the task's grid do not separate the RBF critic from the RFWR one "
       "(issue 38, from swingup-ablation)",
       expected=f"in each protocol, the mean over the last 5 trials of the grid RMSE against V*, RBF and RFWR the "
                f"same within ±{GRID_ERROR_MARGIN} (a tenth of the error of V = 0), by two one-sided paired t tests "
                "at 5 % (TOST; paired by development seed); both protocols must hold")
def grid_error_alike(records: Records):
    return _rbf_against_rfwr(records, "critic_error_grid_final",
                             lambda rbf, rfwr: equivalent_means(rbf, rfwr, margin=GRID_ERROR_MARGIN, paired=True))


def _rbf_above(rbf, rfwr):
    return compare_means(rbf, rfwr, claim="greater", paired=True)


@claim("variants_greedy_sign_separates",
       "The RBF critic's greedy torque has the sign of V*'s on more of the visited states than the RFWR critic's",
       expected="in each protocol, the two-sided 95 % paired t interval over runs of the mean over the last 5 trials "
                "of the sign agreement, RBF minus RFWR, above 0 (paired by development seed); both protocols must "
                "hold")
def greedy_sign_separates(records: Records):
    return _rbf_against_rfwr(records, "greedy_sign_agreement_final", _rbf_above)


@claim("variants_gradient_cosine_separates",
       "The RBF critic's gradient points more nearly along V*'s than the RFWR critic's on the visited states",
       expected="in each protocol, the two-sided 95 % paired t interval over runs of the mean over the last 5 trials "
                "of the cosine between ∇V and ∇V*, RBF minus RFWR, above 0 (paired by development seed); both "
                "protocols must hold")
def gradient_cosine_separates(records: Records):
    return _rbf_against_rfwr(records, "gradient_cosine_final", _rbf_above)


def _targets(reached: dict, median: dict, critics, control: str = "") -> dict:
    """Item 3's target of each of ``critics`` against the RBF critic, under ``control`` (the
    conditions' suffix), for those whose four conditions all have records."""
    def interval(condition: str) -> list:
        m = median[condition]
        return [m["median"], m["median_ci_low"], m["median_ci_high"]]

    rbf_dyna, rbf_ctd = _name("rbf", "dyna_primed", control), _name("rbf", "ctd", control)
    target = {}
    for critic in critics:
        dyna, ctd = _name(critic, "dyna_primed", control), _name(critic, "ctd", control)
        if critic == "rbf" or not {dyna, ctd, rbf_dyna, rbf_ctd} <= set(reached):
            continue
        target[critic] = {
            "dyna_primed_runs_within_10": reached[dyna], "rbf_dyna_primed_runs_within_10": reached[rbf_dyna],
            "dyna_primed_as_often_as_rbf": reached[dyna] >= reached[rbf_dyna],
            "ctd_median_trials_to_45s": interval(ctd), "rbf_ctd_median_trials_to_45s": interval(rbf_ctd),
            "ctd_as_fast_as_rbf": median[ctd]["median_ci_low"] <= median[rbf_ctd]["median_ci_high"],
        }
        target[critic]["met"] = target[critic]["dyna_primed_as_often_as_rbf"] and target[critic]["ctd_as_fast_as_rbf"]
    return target


def aggregates(records: Records) -> dict:
    """Item 3's target for each critic against the RBF critic (module docstring), with the
    value-gradient policy acting (``target``) and with 001's actor acting (``target_actor``)."""
    present = [c.name for c in CONDITIONS if c.name in records.conditions]
    reached = {c: int(np.sum(records.metric(c, "trials_to_45s") <= TARGET_TRIALS)) for c in present}
    median = {c: median_ci(records.metric(c, "trials_to_45s")) for c in present}
    return {"runs_within_10_trials": reached, "target": _targets(reached, median, CRITICS),
            "target_actor": _targets(reached, median, ACTOR_CRITICS, ACTOR)}


# ---------------------------------------------------------------------------------- figures


VALUE_GRADIENT_CONDITIONS = tuple(c for c in CONDITIONS if not c.name.endswith(ACTOR))
figure_time_up = time_up_figure("variants_time_up.png", "Each critic, value-gradient policy (development seeds)",
                                conditions=VALUE_GRADIENT_CONDITIONS)
figure_time_up_actor = time_up_figure("variants_actor_time_up.png",
                                      "Each critic in 001's learner, its actor acting (development seeds)",
                                      conditions=tuple(c for c in CONDITIONS if c.name.endswith(ACTOR)))


def figure_greedy(records: Records, out_dir) -> list:
    """The greedy-action diagnostics per trial and condition, the value-gradient policy acting."""
    titles = {"greedy_sign_agreement": ("Sign of the greedy torque: agreement with V*'s on the visited states",
                                        "fraction of visited states"),
              "greedy_action_error": ("Greedy torque against V*'s, on the visited states", "mean |u - u*| (N m)"),
              "gradient_cosine": ("∇V against ∇V* on the visited states", "mean cosine")}
    shown = [c.name for c in VALUE_GRADIENT_CONDITIONS if c.name in records.conditions]
    return [learning_curves(records, name, out_dir / f"{name}.png", conditions=shown, smoothing=1, hline=None,
                            title=title, ylabel=ylabel)
            for name, (title, ylabel) in titles.items()]


def readme_paragraph(metrics: dict) -> str:
    """README's swingup-critic-variants paragraph, every number read from ``metrics``."""
    claims = {c["id"]: c for c in metrics["claims"]}
    block = metrics["metrics"]
    n, trials = min(metrics["runs"]["per_condition"].values()), int(metrics["scale"]["trials"])

    def final(condition: str, name: str) -> str:
        return f"{block[condition][f'{name}_final']['mean']:.2f}"

    reached = {c: block[c]["trials_to_45s"]["finite"] for c in block if c in {x.name for x in CONDITIONS}}
    verdicts = {c: claims[c]["verdict"] for c in claims}
    sign = {"holds": "separates them", "fails": "does not separate them",
            "undecided": "does not separate them decisively"}[verdicts["variants_greedy_sign_separates"]]
    grid = {"holds": "are alike", "fails": "differ", "undecided": "are not shown alike or different"}[
        verdicts["variants_grid_error_alike"]]
    return (
        f"**`swingup-critic-variants`** ({metrics['figure']}; {n} runs of {trials} real trials per condition on "
        f"development seeds 1000+): what the value-gradient policy makes of each critic, against V*, the RBF critic "
        f"beside the RFWR critic before issue 38 (one λ-return fit per trial). The grid errors "
        f"{grid} (last 5 trials, CTD: RBF {final('rbf_ctd', 'critic_error_grid')}, RFWR one fit "
        f"{final('rfwr_ctd', 'critic_error_grid')}); the sign of the greedy torque {sign} (agreement with V*'s on the "
        f"visited states, CTD: RBF {final('rbf_ctd', 'greedy_sign_agreement')}, RFWR one fit "
        f"{final('rfwr_ctd', 'greedy_sign_agreement')}; DYNA primed: RBF "
        f"{final('rbf_dyna_primed', 'greedy_sign_agreement')}, RFWR one fit "
        f"{final('rfwr_dyna_primed', 'greedy_sign_agreement')}). "
        f"Runs reaching T_up > {GOOD_TIME_UP:.0f} s: RBF {reached['rbf_ctd']} (CTD) and {reached['rbf_dyna_primed']} "
        f"(DYNA primed), RFWR one fit {reached['rfwr_ctd']} and {reached['rfwr_dyna_primed']}. "
        f"{claims_tally(metrics['claims']).capitalize()}." + _target_sentence(metrics, reached)
    )


def _target_sentence(metrics: dict, reached: dict) -> str:
    """The variants against issue 38's target, as metrics.json's ``target`` and ``target_actor``
    have it (the RBF critic is the reference, the RFWR critic before issue 38 what is mended)."""
    sentences = []
    for key, control, where in (("target", "", ""), ("target_actor", ACTOR, " in 001's learner (its actor acting)")):
        for critic, t in metrics["metrics"].get(key, {}).items():
            if critic == "rfwr":
                continue
            median, rbf = t["ctd_median_trials_to_45s"], t["rbf_ctd_median_trials_to_45s"]
            sentences.append(
                f" The `{critic}` critic ({VARIANT_NAMES[critic]}){where} {'meets' if t['met'] else 'misses'} item "
                f"3's target: in DYNA primed {t['dyna_primed_runs_within_10']} runs reach {GOOD_TIME_UP:.0f} s within "
                f"{TARGET_TRIALS} real trials against the RBF critic's {t['rbf_dyna_primed_runs_within_10']}; from "
                f"scratch the median trials to {GOOD_TIME_UP:.0f} s is {_trials(median)} against {_trials(rbf)} (runs "
                f"reaching it at all: {reached[_name(critic, 'ctd', control)]} in CTD, "
                f"{reached[_name(critic, 'dyna_primed', control)]} in DYNA primed; the RFWR critic before issue 38: "
                f"{reached[_name('rfwr', 'ctd', control)]} and {reached[_name('rfwr', 'dyna_primed', control)]}).")
    return "".join(sentences)


def _trials(interval: list) -> str:
    def one(v: float | None) -> str:  # metrics.json stores a never reached (inf) or unbounded end as None
        return "∞" if v is None or v == float("inf") else f"{v:.0f}"

    return f"{one(interval[0])} [{one(interval[1])}, {one(interval[2])}]"


EXPERIMENT = Experiment(
    name="swingup-critic-variants",
    figure="lab investigation of 001 §2.1.1, issue 38",
    description=(
        "What the value-gradient policy makes of each swing-up critic, against V*: on the states each trial "
        "visited, how often the critic's greedy torque has the sign of V*'s, the mean torque difference and the "
        "cosine between the gradients, beside the grid error and T_up; the RFWR critic before issue 38, the RBF "
        "critic and issue 38's two variants (fields, replay), in CTD from scratch and in DYNA with a primed model, "
        "with the value-gradient policy acting and (RFWR, RBF, replay) with 001's actor acting, on development "
        "seeds (1000+)."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=1, params={"trials": 2, "trial_seconds": 20.0}),
        # swingup-rbf-learner's 12 real trials: the RBF learner reaches 45 s by trial ~6 from scratch
        "full": Scale("full", seeds=10, params={"trials": 12, "trial_seconds": TRIAL_SECONDS}),
    },
    run=run,
    figures=(figure_time_up, figure_time_up_actor, figure_greedy, critic_figure),
    claims=(grid_error_alike, greedy_sign_separates, gradient_cosine_separates),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
