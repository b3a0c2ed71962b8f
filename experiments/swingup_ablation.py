"""What limits CTD learning of the swing-up from scratch: 001's learner with its components
swapped, or with one of our open settings moved (a lab investigation, not a figure of 001).

001's learner (``swingup-ctd``'s ``scratch``) has an RFWR value function, an RFWR model of the
dynamics and an RFWR actor that acts. With the critic before issue 38 (one λ-return fit per
trial, ``lab_agent_one_fit`` here) it learned slowly at full scale: over trials 10-30 most runs
sat at T_up ≈ 25-40 s with a mean reward (cos θ) of 0-0.3, swinging up but balancing only part
of the time, and few runs reached 45 s within 50 trials. Since issue 38 its critic replays the
last trials' λ-returns (``_swingup.RFWR_CRITIC``); every RFWR condition here has that critic.

Components (every subset of the three swaps, so each swap is seen alone and in pairs):

- ``lab_agent``: 001's learner unchanged (the baseline, as in swingup-ctd);
- ``true_model``: the pendulum's own equations instead of the learned model;
- ``value_gradient``: the value-gradient action u* acts (Doya's policy) instead of the actor;
- ``rbf_critic``: Doya's (2000) linear critic on a 15 × 15 periodic RBF grid instead of RFWR;
- ``true_model_value_gradient``, ``rbf_true_model``, ``rbf_value_gradient``: two swaps;
- ``doya``: all three swaps together (Doya's own setup; the positive control).

Settings 001 leaves open, one moved at a time, all components as 001's:

- ``critic_memory``: the RFWR critic forgets like the actor (λ 0.99 → 0.999 instead of RFWR's
  0.999 → 0.9999). Why (argued for the critic before issue 38): a critic field saw ~600 updates
  per 60 s trial, so RFWR's memory of ~10⁴ updates averaged ~16 trials of targets computed under
  older policies (the replayed fit makes 18 times as many updates per trial, so its memory now
  spans about one trial's worth of fits);
- ``soft_policy``: ``c = 0.5`` instead of 0.1 in ``u* = u_max tanh(∂f/∂uᵀ ∂V/∂xᵀ / c)``. Why:
  with 0.1, u* is bang-bang wherever V has a slope, and noise inside the saturated sigmoid
  barely perturbs the torque (std ≈ 0.05 N m at the clip against ≈ 2 N m at 0), so braking
  near the top is hardly ever tried;
- ``less_noise``: exploration noise std 0.25 instead of 0.5 inside the sigmoid. Why: near the
  top (base action ≈ 0) 0.5 jitters the torque by ≈ 2 N m over 0.1 s, and T_up is measured in
  the learning trials themselves.
- ``lab_agent_one_fit``: the RFWR critic before issue 38, one λ-return fit per trial instead of
  the replayed λ-returns of 001's learner (``_swingup.RFWR_CRITIC``).

All from scratch, no demonstration, no mental trials, 60 s trials from hanging, the same seeds
as swingup-ctd (so ``lab_agent`` repeats its ``scratch`` runs for the trials run here).
"""

from __future__ import annotations

import sys

from lab.harness import Condition, Experiment, Records, Scale
from lab.harness.plots import learning_curves
from lab.harness.readme import and_list
from lab_experiments._swingup import (GOLDEN, GOOD_TIME_UP, SMOOTHING, TRIAL_SECONDS, critic_figure, make_run,
                                      one_fit_conditions, plot_time_up)

run = make_run()


def _components(critic: str, model: str, control: str) -> dict:
    return {"agent": {"critic": critic, "model": model, "control": control}}


CONDITIONS = (
    Condition("lab_agent", {"agent": {}}),
    Condition("true_model", _components("rfwr", "true", "actor")),
    Condition("value_gradient", _components("rfwr", "rfwr", "value_gradient")),
    Condition("rbf_critic", _components("rbf", "rfwr", "actor")),
    Condition("true_model_value_gradient", _components("rfwr", "true", "value_gradient")),
    Condition("rbf_true_model", _components("rbf", "true", "actor")),
    Condition("rbf_value_gradient", _components("rbf", "rfwr", "value_gradient")),
    Condition("doya", _components("rbf", "true", "value_gradient")),
    Condition("critic_memory", {"agent": {"critic_options": {"lambda_init": 0.99, "lambda_final": 0.999}}}),
    Condition("soft_policy", {"agent": {"c": 0.5}}),
    Condition("less_noise", {"agent": {"noise_sigma": 0.25}}),
    *one_fit_conditions((Condition("lab_agent", {"agent": {}}),)),
)

# one figure pair per question, each with the baseline and Doya's setup for reference
FIGURE_GROUPS = {
    "one_swap": ("one component swapped (doya: all three)",
                 ("lab_agent", "true_model", "value_gradient", "rbf_critic", "doya")),
    "two_swaps": ("two components swapped (doya: all three)",
                  ("lab_agent", "true_model_value_gradient", "rbf_true_model", "rbf_value_gradient", "doya")),
    "settings": ("one open setting moved", ("lab_agent", "critic_memory", "soft_policy", "less_noise",
                                            "lab_agent_one_fit")),
}


def _group_figures(group: str):
    title, conditions = FIGURE_GROUPS[group]

    def figures(records: Records, out_dir):
        shown = [c for c in conditions if c in records.conditions]
        if not shown:  # every run of the group failed: nothing to draw (learning_curves would draw all)
            return []
        return [
            plot_time_up(records, out_dir / f"{group}_time_up.png", conditions=shown,
                         title=f"Swing-up from scratch, {title}"),
            learning_curves(records, "mean_reward", out_dir / f"{group}_mean_reward.png", conditions=shown,
                            smoothing=SMOOTHING, title=f"Mean reward per trial, {title}",
                            ylabel=f"mean cos θ (1: balancing), trailing mean of {SMOOTHING}"),
        ]

    figures.__name__ = f"figures_{group}"
    return figures


# The swaps with the RBF critic as the paragraph names them (rbf_critic alone first), and every
# condition that keeps the RFWR critic.
_RBF_SWAPS = {"rbf_critic": "alone", "rbf_value_gradient": "with the value-gradient policy",
              "rbf_true_model": "with the true model", "doya": "in Doya's full setup"}
_RFWR = ("lab_agent", "true_model", "value_gradient", "true_model_value_gradient", "critic_memory", "soft_policy",
         "less_noise")  # lab_agent_one_fit, the critic before issue 38, is named apart


def readme_paragraph(metrics: dict) -> str:
    """README's swingup-ablation paragraph, every number read from ``metrics`` (metrics.json)."""
    runs, trials = metrics["runs"]["per_condition"], int(metrics["scale"]["trials"])
    reached = {c: metrics["metrics"][c]["trials_to_45s"]["finite"] for c in runs}
    n, good = min(runs.values()), f"{GOOD_TIME_UP:.0f} s"

    def of(c: str) -> str:
        return f"{reached[c]} of {runs[c]}"

    memory = reached["critic_memory"] > max(reached[c] for c in _RFWR if c != "critic_memory")
    others = [c for c in _RFWR if c != "critic_memory" or not memory]
    top = max(reached[c] for c in others)
    if top == n:  # name the conditions where every run got there
        full = [c for c in others if reached[c] == n]
        rest = max((reached[c] for c in others if c not in full), default=0)
        rfwr = (f"every run reached {good} with {and_list([f'`{c}`' for c in full])}, at most {rest} of {n} in the "
                "other conditions")
    else:
        rfwr = f"at most {top} of {n} runs reached {good}" if top else f"no run reached {good}"
        rfwr += " whatever else was swapped"
    if memory:
        rfwr += f", except with a shorter critic memory ({of('critic_memory')})"
    first, *rest = _RBF_SWAPS
    groups: dict[int, list[str]] = {}
    for c in rest:
        groups.setdefault(reached[c], []).append(_RBF_SWAPS[c])
    rbf = ", ".join([f"{of(first)} {_RBF_SWAPS[first]}"] +
                    [f"{k} of {n} {' or '.join(labels)}" for k, labels in groups.items()])
    if min(reached[c] for c in _RBF_SWAPS) > max(reached[c] for c in _RFWR):
        reading = (f"every condition with the RBF critic reached {good} in more runs than any with the RFWR critic, "
                   "as the earlier reading (the value function is the main limit) has it")
    else:
        reading = (f"at n = {n} no swap stands out, so the earlier reading (the value function is the main limit) "
                   "is not supported")
    return (
        f"**`swingup-ablation`** (a {metrics['figure']}): why the swing-up learner is slow, its components (RFWR "
        f"critic, learned model, actor) swapped for Doya's (RBF critic, true model, value-gradient policy), alone and "
        f"in every combination, or one of our open settings moved ({n} runs of {trials} trials from scratch per "
        f"condition). With 001's RFWR critic (replayed λ-returns since issue 38) {rfwr}; with Doya's RBF critic, {rbf}. "
        f"{reading[0].upper()}{reading[1:]}. 001's learner with the critic before issue 38 (one λ-return fit per "
        f"trial, `lab_agent_one_fit`): {of('lab_agent_one_fit')}, against {of('lab_agent')} with its replayed "
        f"λ-returns."
    )


EXPERIMENT = Experiment(
    name="swingup-ablation",
    figure="lab investigation of 001 Fig. 2",
    description=(
        "What keeps 001's CTD learner from learning the swing-up from scratch quickly: its RFWR value function, "
        "learned model and actor are swapped, alone and in every combination, for Doya's (2000) linear RBF "
        "critic, the true equations and the value-gradient policy (all three together are Doya's setup); and "
        "the settings 001 leaves open (the critic's forgetting, the gain scale c, the exploration noise) are "
        "moved one at a time."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=1, params={"trials": 2, "trial_seconds": 20.0}),
        # 3 runs of 30 trials per condition (the CPU of one session): enough to tell a condition that
        # learns to balance early from one that does not; slower learning past trial 30 is not seen
        "full": Scale("full", seeds=3, params={"trials": 30, "trial_seconds": TRIAL_SECONDS}),
    },
    run=run,
    figures=(*(_group_figures(group) for group in FIGURE_GROUPS), critic_figure),
    summary=readme_paragraph,
    golden=GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
