"""The RFWR critic's open settings scored by how well it learns the true value function V*
(issue 19): a lab experiment, not a reproduction.

001 §2.1.1 used RFWR for the swing-up's value function but does not give its settings (initial
distance metric, penalty, forgetting, learning rate of D, w_gen). Choosing them by T_up would tune
the reproduction toward 001's curves; here they are scored instead by the critic's error against
V*, the task's optimal value (``lab.domains.pendulum.optimal_value``), after ``trials`` trials
from scratch (001's learner otherwise: RFWR model and actor, the actor acting), on seeds disjoint
from Figures 2-3's (``SEED_OFFSET`` + run). Per trial each run logs the critic diagnostics of
``_critic_diagnostics`` (error on the visited states and on a fixed grid, coverage, fields) and
T_up, which is recorded beside the score but never ranks a setting.

The grid (ours): one setting moved at a time from the defaults of 001's learner's critic
(``_swingup.rfwr_critic``: replayed λ-returns over ``RFWRCritic`` / ``RFWR``'s init_D 25,
penalty 1e-7, forgetting lambda 0.999 -> 0.9999, init_alpha 250, w_gen 0.2), each to a value
below and above within the ranges Schaal & Atkeson (1998) report using; the critic before issue
38 (``one_fit``, no replay); then the critic's target (``TARGET_SETTINGS``: the λ-return's κ)
and one combination. The score is the
mean over the last ``SCORE_TRIALS`` trials of ``critic_error_grid``; ``aggregates`` rank the
settings by it, beside the grid error of V = 0 and of the best constant value.
"""

from __future__ import annotations

import sys

import numpy as np

import lab
from lab.domains.pendulum.constants import CONTROL_RATE_HZ, TRIAL_SECONDS
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, mean_ci
from lab.harness.plots import learning_curves, save_figure
from lab_experiments._critic_diagnostics import critic_measures, diagnostic_grid, true_value
from lab.learners.ctd.dyna import learning_run
from lab_experiments._swingup import ONE_FIT_CRITIC, swingup_agent, trial_measures

SEED_OFFSET = 1000  # runs 0.. use seeds 1000..: disjoint from Figures 2-3's 0..9
SCORE_TRIALS = 3

SETTINGS = {
    "default": {},
    "one_fit": ONE_FIT_CRITIC,  # the critic before issue 38: one λ-return fit per trial, no replay
    "init_D_5": {"init_D": 5.0},
    "init_D_100": {"init_D": 100.0},
    "penalty_1e-4": {"penalty": 1e-4},
    "penalty_1e-10": {"penalty": 1e-10},
    "short_memory": {"lambda_init": 0.99, "lambda_final": 0.999},
    "long_memory": {"lambda_init": 0.9999, "lambda_final": 0.99999},
    "init_alpha_25": {"init_alpha": 25.0},
    "init_alpha_2500": {"init_alpha": 2500.0},
    "w_gen_0.1": {"w_gen": 0.1},
    "w_gen_0.4": {"w_gen": 0.4},
}
# The critic's target: its lambda-return's trace time constant kappa, an agent setting (Doya's
# 0.1 s; at kappa = tau = 1 s the target is the trial's Monte Carlo return, bootstrapped only at
# its end). Fitted once per trial (``one_fit``), the lambda-return at kappa = 0.1 s weighs the critic's own
# previous values by gamma (1 - lambda) / (1 - gamma lambda) ~ 0.9, so V moves ~10 % of the way
# to the policy's value per trial; a longer kappa should let it track the policy faster.
TARGET_SETTINGS = {"kappa_0.3": {"kappa": 0.3}, "kappa_1": {"kappa": 1.0}}
CONDITIONS = (tuple(Condition(name, {"critic_options": options}) for name, options in SETTINGS.items())
              + tuple(Condition(name, {"critic_options": {}, "agent": options}) for name, options in TARGET_SETTINGS.items())
              + (Condition("kappa_1+short_memory", {"critic_options": SETTINGS["short_memory"], "agent": {"kappa": 1.0}}),))


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    steps = int(round(float(scale.trial_seconds) * CONTROL_RATE_HZ))
    env = lab.make("pendulum", max_episode_steps=steps)
    agent = swingup_agent(seed=SEED_OFFSET + seed, critic_options=dict(condition.critic_options),
                          **condition.params.get("agent", {}))
    curves = learning_run(env, agent, trials=int(scale.trials), steps=steps,
                          trial_measures={**trial_measures(env), **critic_measures(agent.critic)},
                          seed=SEED_OFFSET + seed)
    score = curves["critic_error_grid"][-SCORE_TRIALS:]
    return {"curves": {k: list(v) for k, v in curves.items()},
            "metrics": {"critic_error_grid_final": float(np.mean(score)),
                        "critic_error_visited_final": float(np.mean(curves["critic_error_visited"][-SCORE_TRIALS:])),
                        "critic_coverage_final": float(np.mean(curves["critic_coverage"][-SCORE_TRIALS:])),
                        "time_up_final": float(np.mean(curves["time_up"][-SCORE_TRIALS:]))}}


def aggregates(records: Records) -> dict:
    """The settings ranked by the final grid error against V* (mean and CI over runs)."""
    table = {c: mean_ci(records.metric(c, "critic_error_grid_final")) for c in records.conditions}
    ranking = sorted(table, key=lambda c: table[c]["mean"])
    truth = true_value()(diagnostic_grid())
    return {"ranking_by_critic_error_grid": ranking, "critic_error_grid_final": table,
            # References on the same grid: a critic that learned nothing (V = 0) and the best
            # constant value (V*'s mean there).
            "grid_error_of_v_zero": float(np.sqrt(np.mean(truth**2))), "grid_error_of_best_constant": float(truth.std()),
            "v_star": {"hanging_at_rest": float(true_value()(np.array([np.pi, 0.0]))),
                       "upright_at_rest": float(true_value()(np.array([0.0, 0.0]))),
                       "grid": list(true_value().values.shape), "sweeps": true_value().sweeps}}


def figure_v_star(records: Records, out_dir):
    """V* over (theta, theta_dot), with the diagnostic grid's region marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    value = true_value()
    fig, ax = plt.subplots(figsize=(7.0, 4.6), dpi=120)
    mesh = ax.pcolormesh(value.theta, value.omega, value.values.T, shading="auto", cmap="viridis", vmin=-1, vmax=1)
    fig.colorbar(mesh, ax=ax, label="V* (discounted return, tau = 1 s)")
    grid = diagnostic_grid()
    ax.axhspan(grid[:, 1].min(), grid[:, 1].max(), fill=False, edgecolor="w", ls="--", lw=0.8)
    ax.set(title=f"The swing-up's optimal value ({value.values.shape[0]} x {value.values.shape[1]} grid, "
                 f"|u| <= {value.actions.max():g} N m)", xlabel="theta (rad, 0 upright)", ylabel="theta_dot (rad/s)")
    fig.tight_layout()
    return [save_figure(fig, out_dir / "v_star.png")]


def figure_errors(records: Records, out_dir):
    truth = true_value()(diagnostic_grid())
    references = {"V = 0": float(np.sqrt(np.mean(truth**2))), "best constant V": float(truth.std())}
    return [learning_curves(records, "critic_error_grid", out_dir / "critic_error_grid.png", smoothing=1,
                            title="RFWR critic settings: error against V* on the task's region",
                            ylabel="RMSE of V against V*", hline=references),
            learning_curves(records, "critic_coverage", out_dir / "critic_coverage.png", smoothing=1,
                            title="RFWR critic settings: visited states covered by a trusted field",
                            ylabel="fraction covered", hline=None)]


def _setting_label(name: str) -> str:
    """A condition as the README names it: κ in seconds, the rest by their condition names."""
    if "+" in name:
        return " with ".join(_setting_label(part) for part in name.split("+"))
    if name in TARGET_SETTINGS:
        return f"κ = {TARGET_SETTINGS[name]['kappa']:g} s"
    return f"`{name}`"


def readme_paragraph(metrics: dict) -> str:
    """README's paragraph on the critic settings sweep, every number read from ``metrics``."""
    table = metrics["metrics"]["critic_error_grid_final"]
    ranking = metrics["metrics"]["ranking_by_critic_error_grid"]
    runs = metrics["runs"]["per_condition"].values()
    runs = f"{min(runs)}" if min(runs) == max(runs) else f"{min(runs)}-{max(runs)}"

    def error(name: str) -> str:
        v = table[name]
        return f"{v['mean']:.3f} [{v['ci_low']:.3f}, {v['ci_high']:.3f}]"

    default = table["default"]
    moved = [name for name in ranking if name not in ("default", "one_fit")]  # one_fit is the critic before, named apart
    below = [name for name in moved if table[name]["ci_high"] < default["ci_low"]]
    best = moved[0]
    if below:
        verdict = (f"{', '.join(f'{_setting_label(n)} ({error(n)})' for n in below)} "
                   f"{'lies' if len(below) == 1 else 'lie'} below the defaults' interval ({error('default')})")
    else:
        verdict = (f"No setting's interval lies below the defaults' ({error('default')}; the best, "
                   f"{_setting_label(best)}, {error(best)}), so the defaults stay")
    return (
        f"**`swingup-critic-settings`** (a lab investigation, issue 19): the RFWR critic's open settings (001 gives "
        f"none) and its target (the λ-return's κ), each moved from its default, scored by the critic's error against "
        f"the swing-up's true optimal value V* (`lab/domains/pendulum/optimal_value.py`, value iteration) after "
        f"{metrics['scale']['trials']} trials from scratch (the mean over the last {SCORE_TRIALS}), "
        f"{runs} runs per setting on seeds disjoint from Figures 2-3; T_up recorded, never "
        f"ranking. {verdict}; V = 0 scores {metrics['metrics']['grid_error_of_v_zero']:.3f} and the best constant "
        f"value {metrics['metrics']['grid_error_of_best_constant']:.3f} on the same grid. The defaults are 001's "
        f"learner's critic since issue 38 (replayed λ-returns); the critic before it (`one_fit`, one fit per "
        f"trial) scores {error('one_fit')}."
    )


EXPERIMENT = Experiment(
    name="swingup-critic-settings",
    figure="lab investigation (issue 19)",
    description=(
        "The RFWR critic's open settings (001 does not give them) each moved from the defaults, scored by the "
        "critic's error against the swing-up's true optimal value V* after learning from scratch, on seeds disjoint "
        "from Figures 2-3's; T_up recorded beside, never used to rank."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=1, params={"trials": 2, "trial_seconds": 5.0}),
        "full": Scale("full", seeds=10, params={"trials": 30, "trial_seconds": TRIAL_SECONDS}),
    },
    run=run,
    figures=(figure_v_star, figure_errors),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic; a chaotic learning run amplifies any real change"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
