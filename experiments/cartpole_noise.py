"""The cart-pole LQR expert under increasing sensor noise (a lab experiment, not a paper figure).

It exercises the harness end to end until the paper experiments land, and it is a useful
baseline: every cart-pole demonstration in the lab comes from this expert, so how its
balance and cost degrade with sensor noise bounds what a learner can be shown.

Theory gives one sharp prediction to check: the closed loop is linear near the upright, so
the steady-state expected cost grows with the square of the sensor noise (slope 2 on log-log
axes) for as long as the pole stays up.
"""

from __future__ import annotations

import sys

import numpy as np

import lab
from lab.domains import make_expert
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim
from lab.harness.experiment import verdict_counts
from lab.harness.plots import bars
from lab.harness.readme import claims_tally
from lab.harness.stats import all_of, bootstrap_interval, compare_rate, compare_within
from lab.domains.cartpole.constants import NOMINAL_SENSOR_STD
from lab.rollout import rollout

NOISE_SCALES = (0.0, 1.0, 4.0, 16.0, 32.0)
SETTLE_SECONDS = 2.0  # the start transient (|theta0| <= 0.1 rad) is excluded from the steady cost


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    steps = int(round(scale.trial_seconds * 60))
    std = {name: s * condition.noise_scale for name, s in NOMINAL_SENSOR_STD.items()}
    env = lab.make("cartpole", sensor_noise_std=std, max_episode_steps=steps)
    expert = make_expert("cartpole", env)
    base = env.unwrapped
    Q = np.asarray(base.config.Q_diag)
    settle = int(round(SETTLE_SECONDS / base.dt))
    balance_seconds, steady_cost, balanced_trials = [], [], []
    for trial in range(scale.trials):
        trial_seed = int(np.random.SeedSequence([seed, trial]).generate_state(1)[0])
        traj = rollout(env, expert, steps=steps, seed=trial_seed)
        balanced = traj.T == steps and not traj.info["terminated"]
        balance_seconds.append(traj.T * base.dt)
        balanced_trials.append(balanced)
        cost = np.einsum("ij,j,ij->i", traj.states, Q, traj.states) + base.config.R * traj.actions[:, 0] ** 2
        steady_cost.append(float(np.mean(cost[settle:])) if balanced else float("nan"))
    balance_seconds = np.asarray(balance_seconds)
    return {
        "curves": {"balance_seconds": balance_seconds, "steady_cost": steady_cost},
        "metrics": {
            "balanced_fraction": float(np.mean(balanced_trials)),
            "balance_seconds": float(np.mean(balance_seconds)),
            "steady_cost": float(np.nanmean(steady_cost)) if np.any(np.isfinite(steady_cost)) else float("nan"),
        },
    }


def _name(scale: float) -> str:
    return f"noise_x{scale:g}"


CONDITIONS = tuple(Condition(_name(s), {"noise_scale": s}) for s in NOISE_SCALES)


def _dropped_trials(records: Records, condition: str) -> tuple[int, int]:
    """Trials that dropped the pole and trials in all of ``condition``'s runs (each trial its own
    noise draw and start): a run's balanced fraction times its trials, summed over runs."""
    dropped = trials = 0
    for record in records.of(condition):
        n = len(record["curves"]["balance_seconds"])
        dropped += round((1.0 - record["metrics"]["balanced_fraction"]) * n)
        trials += n
    return dropped, trials


MODERATE_SCALES = (0.0, 1.0, 4.0)
DROP_RATE_MAX = 0.05  # "never" tested as a drop rate below 1 in 20 trials
SLOPE_BOUNDS = (1.8, 2.2)  # ±0.2 around 2, the 10 % the claim allowed before
COST_SCALES = (1.0, 4.0, 16.0)


@claim(
    "expert_balances_at_moderate_noise",
    "Up to 4x the nominal sensor noise the LQR expert never drops the pole",
    expected=f"at each of {', '.join(f'{s:g}x' for s in MODERATE_SCALES)} the share of trials (over all runs, each "
             f"trial its own noise draw) that drop the pole below {DROP_RATE_MAX:g}: its two-sided 95 % "
             f"Clopper-Pearson interval wholly below (level 5 % each; {DROP_RATE_MAX:.0%}: the claim 'never' tested "
             "as a drop rate below 1 in 20 trials)",
)
def balances_at_moderate_noise(records: Records):
    fractions = {c: float(np.mean(records.metric(c, "balanced_fraction"))) for c in map(_name, MODERATE_SCALES)}
    decision = all_of({c: compare_rate(*_dropped_trials(records, c), DROP_RATE_MAX, claim="less") for c in fractions})
    return decision, fractions


def _slope(*costs: np.ndarray) -> float:
    """The log-log slope of the mean steady cost against the noise scale (``COST_SCALES``)."""
    means = [np.mean(c) for c in costs]
    return float(np.polyfit(np.log(COST_SCALES), np.log(means), 1)[0])


@claim(
    "steady_cost_quadratic_in_noise",
    "Steady-state cost grows as the square of the sensor noise while the pole stays up (linear closed loop)",
    expected=f"the log-log slope of mean steady cost vs noise over {COST_SCALES[0]:g}x..{COST_SCALES[-1]:g}x inside "
             f"{SLOPE_BOUNDS[0]:g}-{SLOPE_BOUNDS[1]:g} (±0.2 around 2, the 10 % the claim allowed before): its 90 % "
             "interval wholly inside (equivalence at level 5 %; wholly outside: fails); seeded bootstrap (seed 0, "
             "9999 resamples, percentile), runs resampled within each noise level independently",
)
def cost_quadratic(records: Records):
    scales = np.array(COST_SCALES)
    runs = [records.metric(_name(s), "steady_cost") for s in scales]
    runs = [c[np.isfinite(c)] for c in runs]  # a run with no balanced trial has no steady cost
    costs = np.array([np.mean(c) for c in runs])
    slope = _slope(*runs)
    interval = bootstrap_interval(runs, _slope, seed=0, level=0.90, method="percentile")
    decision = compare_within(interval, SLOPE_BOUNDS, statistic=slope,
                              test="seeded percentile bootstrap 90 % interval of the log-log slope (runs resampled "
                                   f"within each noise level; n = {', '.join(str(c.size) for c in runs)})")
    return decision, {"slope": slope, **{_name(s): float(c) for s, c in zip(scales, costs)}}


@claim(
    "noise_eventually_defeats_expert",
    "At 32x the nominal noise the expert drops the pole in some trials (its robustness is finite)",
    expected="the share of trials at 32x (over all runs) that drop the pole above 0: its two-sided 95 % "
             "Clopper-Pearson interval wholly above (level 5 %: one drop shows it)",
)
def eventually_fails(records: Records):
    fraction = float(np.mean(records.metric(_name(32.0), "balanced_fraction")))
    decision = compare_rate(*_dropped_trials(records, _name(32.0)), 0.0, claim="greater")
    return decision, {"balanced_fraction": fraction}


def figure_cost(records: Records, out_dir):
    return [bars(records, "steady_cost", out_dir / "steady_cost.png", logy=True,
                 title="LQR expert: steady-state one-step cost vs sensor noise", ylabel="cost  sᵀQs + Ru²")]


def figure_balance(records: Records, out_dir):
    return [bars(records, "balance_seconds", out_dir / "balance_seconds.png",
                 title="LQR expert: time balanced per trial vs sensor noise", ylabel="seconds balanced")]


def readme_paragraph(metrics: dict) -> str:
    """README's paragraph on the expert under sensor noise, every number read from ``metrics``."""
    claims = {c["id"]: c for c in metrics["claims"]}
    counts, total = verdict_counts(metrics["claims"]), len(metrics["claims"])
    block = metrics["metrics"]
    runs, trials = metrics["runs"]["per_condition"], metrics["scale"]["trials"]
    balanced = {s: round(block[_name(s)]["balanced_fraction"]["mean"] * runs[_name(s)] * trials) for s in NOISE_SCALES}
    steady = [s for s in NOISE_SCALES if balanced[s] == runs[_name(s)] * trials]
    up_to = steady[-1] if steady == list(NOISE_SCALES[:len(steady)]) and steady else None
    worst = NOISE_SCALES[-1]
    quadratic = claims["steady_cost_quadratic_in_noise"]["measured"]
    costs = [(float(k[len("noise_x"):]), v) for k, v in quadratic.items() if k.startswith("noise_x")]
    nominal = (f"{NOMINAL_SENSOR_STD['cart_position'] * 1e3:g} mm, {NOMINAL_SENSOR_STD['cart_velocity'] * 1e2:g} cm/s, "
               f"{NOMINAL_SENSOR_STD['pole_angle'] * 1e3:g} mrad, {NOMINAL_SENSOR_STD['pole_angular_velocity'] * 1e3:g} mrad/s")
    verdict = (f"all {total} of its claims hold" if counts["holds"] == total
               else claims_tally(metrics["claims"], owner="its", noun="claims"))
    grows = {"holds": "as the square of the noise", "fails": "with the noise",
             "undecided": "with the noise (whether as its square is undecided)"}[
        claims["steady_cost_quadratic_in_noise"]["verdict"]]
    seconds = block[_name(worst)]["balance_seconds"]
    return (
        f"**`cartpole-noise`** (a lab baseline, no paper figure): the LQR expert behind every cart-pole demonstration, "
        f"from perturbed starts under sensor noise of {NOISE_SCALES[0]:g} to {worst:g} times a nominal encoder level "
        f"({nominal}), {max(runs.values())} runs of {trials} trials of {metrics['scale']['trial_seconds']:g} s per "
        f"level; {verdict}. "
        + (f"It balances every trial up to {up_to:g}x the nominal noise. " if up_to is not None else "")
        + f"While the pole stays up its steady-state cost grows "
        f"{grows} "
        f"(log-log slope {quadratic['slope']:.2f} over {costs[0][0]:g}x-{costs[-1][0]:g}x: "
        + ", ".join(f"{c:.3g} at {s:g}x" for s, c in costs)
        + f"), as the linear closed loop predicts; at {worst:g}x it balances {balanced[worst]} of its "
        f"{runs[_name(worst)] * trials} trials, which end after {seconds['mean']:.1f} s "
        f"[{seconds['ci_low']:.1f}, {seconds['ci_high']:.1f}] on average."
    )


EXPERIMENT = Experiment(
    name="cartpole-noise",
    figure="lab baseline: cart-pole LQR expert vs sensor noise (no paper figure)",
    description=(
        "The LQR expert that produces every cart-pole demonstration, run from perturbed starts "
        "(|theta0| <= 0.1 rad) under sensor noise of 0 to 32 times a nominal encoder level. "
        "It exercises the harness until the paper experiments land and bounds what a learner "
        "can be shown. Near the upright the closed loop is linear, so the steady-state cost "
        "should grow as the square of the noise while the pole stays up."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=3, params={"trials": 2, "trial_seconds": 10.0}),
        # 15 seeds (issue 40): "never drops" is tested as a drop rate below 5 %, which 0 drops in 72 trials or
        # more show (Clopper-Pearson); 10 runs of 5 trials could not.
        "full": Scale("full", seeds=15, params={"trials": 5, "trial_seconds": 60.0}),
    },
    run=run,
    figures=(figure_cost, figure_balance),
    claims=(balances_at_moderate_noise, cost_quadratic, eventually_fails),
    summary=readme_paragraph,
    # Same seeds, same versions: the curves are bit-identical. 1e-9 relative absorbs only
    # summation-order differences of BLAS builds, far below any behavioural change.
    golden=GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic simulation; only float summation order may differ"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
