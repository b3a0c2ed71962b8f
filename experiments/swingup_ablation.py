"""What limits CTD learning of the swing-up from scratch: 001's learner with its components
swapped, or with one of our open settings moved (a lab investigation, not a figure of 001).

001's learner (``swingup-ctd``'s ``scratch``) has an RFWR value function, an RFWR model of the
dynamics and an RFWR actor that acts. At full scale it learns slowly: over trials 10-30 most
runs sit at T_up ≈ 25-40 s with a mean reward (cos θ) of 0-0.3, swinging up but balancing
only part of the time, and few runs reach 45 s within 50 trials.

Components (every subset of the three swaps, so each swap is seen alone and in pairs):

- ``lab_agent``: 001's learner unchanged (the baseline, as in swingup-ctd);
- ``true_model``: the pendulum's own equations instead of the learned model;
- ``value_gradient``: the value-gradient action u* acts (Doya's policy) instead of the actor;
- ``rbf_critic``: Doya's (2000) linear critic on a 15 × 15 periodic RBF grid instead of RFWR;
- ``true_model_value_gradient``, ``rbf_true_model``, ``rbf_value_gradient``: two swaps;
- ``doya``: all three swaps together (Doya's own setup; the positive control).

Settings 001 leaves open, one moved at a time, all components as 001's:

- ``critic_memory``: the RFWR critic forgets like the actor (λ 0.99 → 0.999 instead of RFWR's
  0.999 → 0.9999). Why: a critic field sees ~600 updates per 60 s trial, so RFWR's memory of
  ~10⁴ updates averages ~16 trials of targets computed under older policies;
- ``soft_policy``: ``c = 0.5`` instead of 0.1 in ``u* = u_max tanh(∂f/∂uᵀ ∂V/∂xᵀ / c)``. Why:
  with 0.1, u* is bang-bang wherever V has a slope, and noise inside the saturated sigmoid
  barely perturbs the torque (std ≈ 0.05 N m at the clip against ≈ 2 N m at 0), so braking
  near the top is hardly ever tried;
- ``less_noise``: exploration noise std 0.25 instead of 0.5 inside the sigmoid. Why: near the
  top (base action ≈ 0) 0.5 jitters the torque by ≈ 2 N m over 0.1 s, and T_up is measured in
  the learning trials themselves.

All from scratch, no demonstration, no mental trials, 60 s trials from hanging, the same seeds
as swingup-ctd (so ``lab_agent`` repeats its ``scratch`` runs for the trials run here).
"""

from __future__ import annotations

import sys

from lab.harness import Condition, Experiment, Records, Scale
from lab.harness.plots import learning_curves
from lab_experiments._swingup import GOLDEN, SMOOTHING, TRIAL_SECONDS, critic_figure, make_run, plot_time_up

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
)

# one figure pair per question, each with the baseline and Doya's setup for reference
FIGURE_GROUPS = {
    "one_swap": ("one component swapped (doya: all three)",
                 ("lab_agent", "true_model", "value_gradient", "rbf_critic", "doya")),
    "two_swaps": ("two components swapped (doya: all three)",
                  ("lab_agent", "true_model_value_gradient", "rbf_true_model", "rbf_value_gradient", "doya")),
    "settings": ("one open setting moved", ("lab_agent", "critic_memory", "soft_policy", "less_noise")),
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
    golden=GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
