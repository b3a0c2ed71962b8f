"""Where the swing-up critic's error against V* comes from (issue 19, item 2): a lab
investigation.

``swingup-critic-settings`` found 001's learner's RFWR critic before issue 38 (one λ-return fit
per trial) further from the optimal value V* after 30 trials (grid RMSE ~0.45) than the best
constant (0.34), whatever single setting moved.
Three things could limit it: RFWR's representation, the states the learner visits (its
coverage), and its targets (the λ-returns of the policy the learner acts by, whose value V^π is
below V* for as long as that policy is poor). Each condition here removes one, on the critic's
default settings (001's learner's, ``_swingup.rfwr_critic``: replayed λ-returns since issue 38,
for the critics that learn from their own targets; the shadow and ``supervised_region``, fitted
to V* directly, have no end-of-trial fit to replay), on seeds disjoint from Figures 2-3's and
the settings sweep's (``SEED_OFFSET`` + run):

- ``learner``: 001's learner from scratch (``swingup_agent``), as in the settings sweep; beside
  its critic a *shadow* RFWR critic is fitted, after each trial, to V* itself at the states that
  trial visited (``shadow_error_*``): what the learner's exploration would allow with perfect
  targets. Its own critic minus its shadow is the cost of the targets.
- ``supervised_region``: an RFWR critic fitted to V* at as many states per trial as a trial has,
  drawn uniformly over the diagnostic region: the representation's ceiling.
- ``optimal_behaviour``: an RFWR critic learning from its own λ-return targets (the learner's
  update, ``RFWRCritic.record`` and ``end_trial``) on trials acted by V*'s greedy policy with the
  learner's exploration noise: the targets when behaviour is (near) optimal.

``learner_one_fit`` and ``optimal_behaviour_one_fit`` repeat the two conditions whose critic
learns from its own targets with the critic before issue 38 (one λ-return fit per trial).

Measures per trial (``_critic_diagnostics``): the error against V* on the diagnostic grid and on
the trial's states, the coverage and the number of fields.
"""

from __future__ import annotations

import math
import sys

import numpy as np

import lab
from lab.domains.pendulum.constants import CONTROL_RATE_HZ, MAX_TORQUE, TRIAL_SECONDS
from lab.domains.pendulum.optimal_value import GreedyPolicy
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim, mean_ci
from lab.harness.readme import claims_tally
from lab.harness.stats import compare_means
from lab.harness.plots import learning_curves, save_figure
from lab.learners.ctd.actor import LowPassNoise
from lab.learners.ctd.agent import DEFAULT_KAPPA, DEFAULT_TAU
from lab.learners.ctd.critics import RFWRCritic
from lab.learners.ctd.dyna import learning_run
from lab.learners.ctd.state import wrap_state
from lab.policy import Policy
from lab.rollout import rollout
from lab_experiments._critic_diagnostics import DIAGNOSTICS, critic_measures, diagnostic_grid, true_value
from lab_experiments._swingup import ONE_FIT, ONE_FIT_CRITIC, rfwr_critic, swingup_agent, trial_measures

SEED_OFFSET = 2000  # runs 0.. use seeds 2000..: disjoint from Figures 2-3's 0..9 and the settings sweep's 1000..
SCORE_TRIALS = 3  # the final error: the mean over the last trials, as in swingup-critic-settings
NOISE_SIGMA, NOISE_TAU = 0.5, 0.1  # the learner's exploration (CTDAgent's defaults)

CONDITIONS = (
    Condition("learner", {"source": "learner"}),
    Condition("supervised_region", {"source": "supervised_region"}),
    Condition("optimal_behaviour", {"source": "optimal_behaviour"}),
    # the critic before issue 38 (one λ-return fit per trial) where the critic learns from its own targets
    Condition("learner" + ONE_FIT, {"source": "learner", "critic_options": ONE_FIT_CRITIC}),
    Condition("optimal_behaviour" + ONE_FIT, {"source": "optimal_behaviour", "critic_options": ONE_FIT_CRITIC}),
)
SOURCES = {c.name: c.source for c in CONDITIONS}


def _fit_to_v_star(critic: RFWRCritic, states: np.ndarray) -> None:
    """One pass over ``states`` (shuffled by the critic's seeded RFWR) with V* as the target."""
    X = np.array([wrap_state(x) for x in states])
    critic.rfwr_.update_batch(X, true_value()(X)[:, None], shuffle=True)


class NoisyGreedy(Policy):
    """V*'s greedy torque with the learner's exploration, put in the way the learner puts it
    (inside the sigmoid: ``u = u_max tanh(atanh(u*/u_max) + n)``)."""

    def __init__(self, seed: int, dt: float):
        self.greedy = GreedyPolicy(true_value())
        self.noise = LowPassNoise(NOISE_SIGMA, NOISE_TAU, dt, np.random.default_rng(seed))

    def reset(self) -> None:
        self.noise.reset()

    def act(self, observation) -> np.ndarray:
        base = float(self.greedy.act(observation)[0])
        z = math.atanh(min(max(base / MAX_TORQUE, -0.995), 0.995)) + self.noise()
        return np.array([MAX_TORQUE * math.tanh(z)])

    def observe(self, action) -> None:
        pass


def _critic_trials(env, critic: RFWRCritic, learn, trials: int, steps: int, seed: int) -> dict[str, list[float]]:
    """``trials`` trials of ``NoisyGreedy`` in ``env``; after each, ``learn(critic, trajectory)``,
    then the critic's measures on the trajectory."""
    policy, measures = NoisyGreedy(seed, env.unwrapped.dt), critic_measures(critic)
    curves: dict[str, list[float]] = {name: [] for name in measures}
    for trial in range(trials):
        trajectory = rollout(env, policy, steps=steps, seed=int(np.random.SeedSequence([seed, trial]).generate_state(1)[0]))
        learn(critic, trajectory)
        for name, measure in measures.items():
            curves[name].append(float(measure(trajectory)))
    return curves


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    steps = int(round(float(scale.trial_seconds) * CONTROL_RATE_HZ))
    trials, run_seed = int(scale.trials), SEED_OFFSET + seed
    env = lab.make("pendulum", max_episode_steps=steps)
    dt = env.unwrapped.dt
    critic_seed = int(np.random.SeedSequence([run_seed, 3]).generate_state(1)[0])
    rng = np.random.default_rng(np.random.SeedSequence([run_seed, 4]))
    critic_options = dict(condition.params.get("critic_options", {}))
    if condition.source == "learner":
        agent = swingup_agent(seed=run_seed, critic_options=critic_options)
        shadow = RFWRCritic(seed=critic_seed)
        shadow_measures = critic_measures(shadow)

        def fit_shadow(trajectory):  # a measure with a side effect: it runs after the agent learned the trial
            _fit_to_v_star(shadow, trajectory.states)
            return 0.0

        measures = {**trial_measures(env), **critic_measures(agent.critic), "shadow_fit": fit_shadow,
                    **{f"shadow_{name[len('critic_'):]}": m for name, m in shadow_measures.items()}}
        curves = learning_run(env, agent, trials=trials, steps=steps, trial_measures=measures, seed=run_seed)
        curves.pop("shadow_fit")
    elif condition.source == "supervised_region":
        grid = diagnostic_grid()
        low, high = grid.min(axis=0), grid.max(axis=0) + np.array([2 * np.pi / len(np.unique(grid[:, 0])), 0.0])

        def fit_region(critic, trajectory):
            _fit_to_v_star(critic, rng.uniform(low, high, size=(len(trajectory.states), 2)))

        curves = _critic_trials(env, RFWRCritic(seed=critic_seed), fit_region, trials, steps, run_seed)
    else:
        def own_targets(critic, trajectory):
            X = np.array([wrap_state(x) for x in trajectory.states])
            rewards = 0.5 * (np.cos(X[:-1, 0]) + np.cos(X[1:, 0]))  # the learner's trapezoidal reward
            critic.record(X[:-1], rewards, X[1:], dt=dt, tau=DEFAULT_TAU, kappa=DEFAULT_KAPPA)
            critic.end_trial()

        curves = _critic_trials(env, rfwr_critic(seed=critic_seed, **critic_options), own_targets, trials, steps,
                                run_seed)
    final = {f"{name}_final": float(np.mean(values[-SCORE_TRIALS:])) for name, values in curves.items()}
    return {"curves": {k: list(map(float, v)) for k, v in curves.items()}, "metrics": final}


def _final(records: Records, condition: str, name: str) -> dict:
    return mean_ci(records.metric(condition, f"{name}_final"))


@claim("critic_rfwr_represents_v_star",
       "RFWR's representation is not what keeps the critic from V*: fitted to V* itself it comes far closer",
       expected="two-sided 95 % Welch interval of the final grid error against V*, learner's critic - "
                "supervised_region's, above 0 (level 5 %)")
def represents(records: Records):
    ceiling, learner = (records.metric(c, "critic_error_grid_final") for c in ("supervised_region", "learner"))
    return (compare_means(learner, ceiling, claim="greater"),
            {"supervised_region": mean_ci(ceiling), "learner": mean_ci(learner)})


@claim("critic_targets_cost_more_than_coverage",
       "On the states the learner visits, V* could be learned far better than the learner's critic learns it: its "
       "targets, not its exploration, keep it from V*",
       expected="two-sided 95 % paired t interval (the same runs) of the final error on the learner's visited states, "
                "its critic - its shadow (fitted to V* on the same states), above 0 (level 5 %)")
def targets_cost(records: Records):
    own, shadow = (records.metric("learner", f"{kind}_error_visited_final") for kind in ("critic", "shadow"))
    return (compare_means(own, shadow, claim="greater", paired=True),
            {"learner_critic": mean_ci(own), "shadow": mean_ci(shadow)})


def aggregates(records: Records) -> dict:
    """Final (last ``SCORE_TRIALS`` trials) errors against V*, coverage and fields per source,
    the learner's shadow beside it, and the grid references (V = 0, the best constant)."""
    table = {}
    for condition in records.conditions:
        names = list(DIAGNOSTICS)
        if SOURCES.get(condition) == "learner":
            names += ["shadow_error_grid", "shadow_error_visited", "time_up"]
        table[condition] = {name: _final(records, condition, name) for name in names}
    truth = true_value()(diagnostic_grid())
    return {"final": table, "grid_error_of_v_zero": float(np.sqrt(np.mean(truth**2))),
            "grid_error_of_best_constant": float(truth.std())}


def figure_errors(records: Records, out_dir):
    """Grid and visited-state error against V* per trial: the three sources and the learner's shadow."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    truth = true_value()(diagnostic_grid())
    lines = (("learner", "critic_error", "tab:red", "-", "learner's critic"),
             ("learner", "shadow_error", "tab:orange", "-", "shadow: V* on the learner's states"),
             ("optimal_behaviour", "critic_error", "tab:green", "-", "own targets, V*'s greedy behaviour"),
             ("supervised_region", "critic_error", "tab:blue", "-", "V* on the whole region"),
             ("learner" + ONE_FIT, "critic_error", "tab:red", "--", "learner's critic, one fit per trial"),
             ("optimal_behaviour" + ONE_FIT, "critic_error", "tab:green", "--", "own targets, one fit per trial"))
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.0), dpi=120, sharey=True)
    for ax, where in zip(axes, ("grid", "visited")):
        for condition, prefix, colour, style, label in lines:
            if condition not in records.conditions:
                continue
            curve = records.curve(condition, f"{prefix}_{where}")
            mean = curve.mean(axis=0)
            trials = np.arange(1, mean.size + 1)
            ax.plot(trials, mean, color=colour, ls=style, label=label)
            if curve.shape[0] > 1:
                half = 1.96 * curve.std(axis=0, ddof=1) / np.sqrt(curve.shape[0])
                ax.fill_between(trials, mean - half, mean + half, color=colour, alpha=0.2)
        if where == "grid":
            ax.axhline(float(np.sqrt(np.mean(truth**2))), color="grey", ls=":", label="V = 0")
            ax.axhline(float(truth.std()), color="grey", ls="--", label="best constant V")
        ax.set(title=f"error against V* on {'the task region grid' if where == 'grid' else 'the trial states'}",
               xlabel="trial", yscale="log")
    axes[0].set_ylabel("RMSE of V against V*")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return [save_figure(fig, out_dir / "critic_error_sources.png")]


def figure_time_up(records: Records, out_dir):
    """The learner's T_up with each critic (the other sources act by V*'s greedy policy and log none)."""
    learners = [c for c in records.conditions if SOURCES.get(c) == "learner"]
    return [learning_curves(records, "time_up", out_dir / "learner_time_up.png", conditions=learners, smoothing=1,
                            title="swingup-critic-ceiling: the learner's T_up (for reference)", ylabel="T_up (s)")]


def _claims_verdict(claims: list[dict]) -> str:
    if all(c["verdict"] == "holds" for c in claims):
        return "both its claims hold" if len(claims) == 2 else f"all {len(claims)} of its claims hold"
    return claims_tally(claims, owner="its", noun="claims")


def readme_paragraph(metrics: dict) -> str:
    """README's paragraph on where the critic's error comes from, every number read from ``metrics``."""
    claims = {c["id"]: c for c in metrics["claims"]}
    final = metrics["metrics"]["final"]
    learner, own = final["learner"], final["optimal_behaviour"]
    represents, targets = claims["critic_rfwr_represents_v_star"], claims["critic_targets_cost_more_than_coverage"]
    ceiling = represents["measured"]["supervised_region"]["mean"]
    shadow = targets["measured"]["shadow"]["mean"]
    visited = targets["measured"]["learner_critic"]["mean"]
    if represents["verdict"] == "holds" and targets["verdict"] == "holds":
        reading = "neither the representation nor the coverage limits it, its targets do"
    else:  # "may limit" and "not shown": a claim that fails or is undecided says no more than that
        reading = (f"the representation {'does not limit' if represents['verdict'] == 'holds' else 'may limit'} it, "
                   f"and its targets {'cost more' if targets['verdict'] == 'holds' else 'are not shown to cost more'} "
                   "than its coverage")
    return (
        f"**`swingup-critic-ceiling`** (a lab investigation, issue 19): the settings sweep's critic error against V* "
        f"taken apart, on the critic's default settings, {metrics['runs']['per_condition']['learner']} runs "
        f"of {metrics['scale']['trials']} trials per source; {_claims_verdict(metrics['claims'])}. "
        f"The same RFWR fitted to V* itself reaches {ceiling:.3f} on the grid, and "
        f"fitted to V* on exactly the states the learner visits {shadow:.3f} on those states, against the learner "
        f"critic's {visited:.3f} ({learner['critic_error_grid']['mean']:.3f} on the grid): {reading} (a critic on "
        f"its own λ-returns under V*'s greedy behaviour is still {own['critic_error_grid']['mean']:.3f} from V* on "
        f"the grid after the {metrics['scale']['trials']} trials, where V = 0 scores "
        f"{metrics['metrics']['grid_error_of_v_zero']:.3f} and the best constant value "
        f"{metrics['metrics']['grid_error_of_best_constant']:.3f}). Every swing-up run now logs these diagnostics per "
        f"trial (`critic_error_grid.png`, `critic_coverage_grid.png` beside each experiment's T_up figure). The critic "
        f"is 001's learner's since issue 38 (replayed λ-returns); the critic before it (one fit per trial) ends at "
        f"{final['learner' + ONE_FIT]['critic_error_grid']['mean']:.3f} on the grid in the learner and "
        f"{final['optimal_behaviour' + ONE_FIT]['critic_error_grid']['mean']:.3f} on its own λ-returns under V*'s "
        f"behaviour."
    )


EXPERIMENT = Experiment(
    name="swingup-critic-ceiling",
    figure="lab investigation (issue 19)",
    description=(
        "The RFWR critic's error against the swing-up's optimal value V* taken apart: 001's learner with a shadow "
        "critic fitted to V* on the states it visits (coverage), a critic fitted to V* over the whole region "
        "(representation), and a critic learning from its own lambda-return targets on V*'s greedy behaviour "
        "(targets)."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=1, params={"trials": 2, "trial_seconds": 5.0}),
        "full": Scale("full", seeds=10, params={"trials": 30, "trial_seconds": TRIAL_SECONDS}),
    },
    run=run,
    figures=(figure_errors, figure_time_up),
    claims=(represents, targets_cost),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic; a chaotic learning run amplifies any real change"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
