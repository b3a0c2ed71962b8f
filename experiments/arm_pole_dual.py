"""Beyond both papers: the pole-balancing demonstrator identified as a dynamic policy (000's answer
on 001's problem), in closed loop, with DAgger and growing demonstrations.

001 found that a person balancing a pole uses internal state, so a policy regressed from the
demonstration is often not stabilising, and fell back on learning a model (``arm-pole``). 000's
answer to internal state is to identify a *dynamic* policy. This experiment tries 000's answer
on 001's task: the arm-held pole (``lab/ArmPole-v0``), a modelled person per run
(``lab.domains.arm_pole.experts``), 117 ms-late stereo vision.

What the learners get is what a robot watching the person would record, never the simulator's
state (``vision_view``):

- observations: the env's observation, the two blobs' triangulated positions, 7 frames late;
- actions: the fingertip's acceleration observed from vision (001's "u = x_dd observed"), a
  Savitzky-Golay second derivative (window 15, quadratic, centred) of the measured fingertip,
  shifted back by the delay to the step whose command caused it (the mean of the two instants
  the command was held between). Rows whose estimate would need frames beyond the recording, or
  a window cut by its start, are left out.

A learned policy then drives the arm: its output is the fingertip acceleration commanded to the
arm's servo, and it conditions on (``observe``) that command, the one thing about its own
actions the robot knows at once. Conditions:

- ``ridge``, ``kernel`` (reactive) and ``n4sid``, ``hsepsr`` (dynamic): 000's learners
  (``lab.learners.policy_id.registry``, hyperparameters by time-blocked cross-validation) on the
  vision channel above; the issue's main conditions and every claim's.
- ``<learner>_commanded`` (an investigation): the same learner with the commands the robot's
  servo received as the actions (the lab's person moves the robot's own fingertip, so the robot
  has them; a person demonstrating with their own hand, as in 001, would not).
- ``<learner>_ideal_servo`` (an investigation): the observed actions again, but demonstrated on
  and executed by an arm whose servo does what it is told (``IDEAL_SERVO``), after the main
  demonstration only: is it the servo's errors, which the person compensated and a copy of what
  their hand did does not, or the channel itself that a learned policy lacks?
- ``recipe``: 001's model-based recipe of ``arm-pole`` (``PredictiveLQR``) learned from the same
  demonstration, each evaluation trial from the demonstration's model alone.
- ``demonstrator``: the person themself: the upper reference.

Per run and policy condition: a fit on the first ``demo_seconds`` of one long demonstration
(``data efficiency``), its held-out RMSE of the expected action on another demonstration of the
same person (000's score: teacher forcing; beside it the same error with the policy conditioned
on its own outputs, ``free_run_rmse``), and its closed-loop balance time over
``eval_trials`` trials of up to ``trial_seconds`` (the same trial seeds for every condition),
while the person labels every state it visits. DAgger (Ross et al. 2011) from the
``dagger_demo_seconds`` fit, the person labelling: ``dagger_rounds`` rounds of one rollout each,
the person's action executed with probability ``DAGGER_BETA ** (round + 1)`` (so that a policy
that drops the pole at once still visits states near the person's), each round's policy
evaluated as the others.

Choices where neither paper nor the issue says (ours): the demonstrations are nested prefixes of
one recording, as a longer demonstration is a shorter one continued; the held-out demonstration
is ``test_seconds`` long; DAgger's labels are the person's commands (a labeller's answer is what
they would do, not what the servo made of it) for both action channels.
"""

from __future__ import annotations

import copy
import sys
import warnings

import numpy as np
from scipy.stats import ConstantInputWarning, spearmanr

from lab.data import Trajectory
from lab.domains.arm_pole import person
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim, mean_ci
from lab.harness.aggregate import learner_row
from lab.harness.plots import ci_error_bars, save_figure
from lab.harness.readme import claims_tally
from lab.harness.stats import LEVEL, all_of, any_of, bootstrap_interval, compare_by_interval, compare_means, median_ci
from lab.learners import DAgger
from lab.learners.policy_id.evaluation import expected_action_rmse, free_run_rmse, normalised_rmse
from lab.learners.policy_id.external import is_spec, make_learner, takes_targets
from lab.learners.policy_id.registry import DYNAMIC, REACTIVE, make_policy_learner
from lab.rollout import rollout
from lab_experiments._arm_pole import (BALANCED_SECONDS, make_env, measured, recipe_from_demonstration, run_setup,
                                       seed_for, trial)
from lab_experiments._arm_pole_demonstrations import (CHANNELS, closed_loop, evaluation_seeds, person_labeller,
                                                      person_parameters, record_demonstration, vision_view)

LEARNERS = REACTIVE + DYNAMIC
DAGGER_BETA = 0.5  # Ross et al.'s beta_r = p ** (r + 1), here p = 0.5
SPEARMAN_MIN = 0.5  # issue 18: "Spearman rho > 0.5"
IDEAL_SERVO = {"mass_error": 0.0, "torque_noise": 0.0}  # the investigation's arm: it executes what it is told


def _condition_name(learner: str, channel: str) -> str:
    return learner if channel == "observed" else f"{learner}_{channel}"


_POLICY_CONDITIONS = {
    _condition_name(learner, channel): Condition(_condition_name(learner, channel),
                                                 {"kind": "policy", "learner": learner, "channel": channel})
    for channel in CHANNELS for learner in LEARNERS
}
# The sweep runs the conditions in this order: the slowest (N4SID on the observed actions, whose
# prediction-error refinement takes minutes per fit) last, so that a sweep cut short has the rest.
# Investigation: the observed actions, demonstrated on and executed by an arm whose servo does
# what it is told (no mass or torque error), after the main demonstration only (no DAgger).
_IDEAL_SERVO_CONDITIONS = {
    f"{learner}_ideal_servo": Condition(f"{learner}_ideal_servo", {"kind": "policy", "learner": learner, "channel": "observed",
                                                                   "robot": "ideal", "protocol": "main"})
    for learner in LEARNERS
}
CONDITIONS = tuple(_POLICY_CONDITIONS[name] for name in
                   ("ridge", "kernel", "hsepsr", "ridge_commanded", "kernel_commanded", "hsepsr_commanded")) + (
    Condition("recipe", {"kind": "recipe"}), Condition("demonstrator", {"kind": "demonstrator"}),
    *(_IDEAL_SERVO_CONDITIONS[f"{name}_ideal_servo"] for name in ("ridge", "kernel", "hsepsr")),
    _POLICY_CONDITIONS["n4sid_commanded"], _IDEAL_SERVO_CONDITIONS["n4sid_ideal_servo"], _POLICY_CONDITIONS["n4sid"])


def _prefix(recording: Trajectory, seconds: float, dt: float) -> Trajectory:
    n = min(recording.T, int(round(seconds / dt)))
    return Trajectory(t=recording.t[:n], observations=recording.observations[:n], actions=recording.actions[:n],
                      name=recording.name)


def _learner(condition: Condition, seed: int):
    """The condition's learner, unfitted: one of 000's, or a user's (``lab run arm-pole-dual
    --learner``), scored on the observed channel as the main conditions are."""
    if is_spec(condition.learner):
        return make_learner(condition.learner, seed, condition.params.get("window", 1))
    return make_policy_learner(condition.learner, seed)


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    setup = run_setup(seed)
    robot = IDEAL_SERVO if condition.params.get("robot") == "ideal" else {}
    env = make_env(setup, float(scale.trial_seconds), **robot)
    dt, delay = env.unwrapped.dt, env.unwrapped.task.delay_frames
    main_length = float(scale.dagger_demo_seconds)
    full = condition.params.get("protocol", "full") == "full"
    lengths = [float(s) for s in scale.demo_seconds] if full else [main_length]
    metrics: dict[str, float] = {"pole_length": setup["pole_length"]}
    curves: dict[str, list[float]] = {"balance_s": []}
    parameters = person_parameters(env, setup)
    if condition.kind != "demonstrator":
        train, attempts = record_demonstration(setup, max(lengths), seed_for(seed, 1), parameters, **robot)
        metrics["demo_attempts"] = float(attempts)

    if condition.kind == "demonstrator":
        demonstrator = person_labeller(env, parameters, seed)
        seconds = [rollout(env, demonstrator, steps=env.unwrapped.config.max_episode_steps, seed=s).T * dt
                   for s in evaluation_seeds(seed, int(scale.eval_trials))]
        curves["balance_s"] = [float(np.mean(seconds))] * len(lengths)  # independent of the demonstration
    elif condition.kind == "recipe":
        for seconds in lengths:
            demo = _prefix(train, seconds, dt)
            learner = recipe_from_demonstration(env, seed, demo, setup["pole_length"])
            balanced = [trial(env, copy.deepcopy(learner), s, setup["pole_length"])[0]
                        for s in evaluation_seeds(seed, int(scale.eval_trials))]
            curves["balance_s"].append(float(np.mean(balanced)))
    else:
        test, _ = record_demonstration(setup, float(scale.test_seconds), seed_for(seed, 2), parameters, **robot)
        test_view = vision_view(test, setup["pole_length"], dt, delay, condition.channel)
        labeller = person_labeller(env, parameters, seed)
        curves.update(rmse=[], nrmse=[], free_run_rmse=[], label_rmse=[])
        fitted = {}
        for seconds in lengths:
            demo = vision_view(_prefix(train, seconds, dt), setup["pole_length"], dt, delay, condition.channel)
            learner = _learner(condition, seed).fit([demo])
            fitted[seconds] = (learner, demo)
            curves["rmse"].append(expected_action_rmse(learner, [test_view]))
            curves["nrmse"].append(normalised_rmse(learner, [demo], [test_view]))
            curves["free_run_rmse"].append(free_run_rmse(learner, [test_view]))
            balance, label_rmse = closed_loop(env, learner, labeller, seed, scale)
            curves["balance_s"].append(balance)
            curves["label_rmse"].append(label_rmse)
    if condition.kind == "policy" and full and takes_targets(fitted[main_length][0]):
        base, demo = fitted[main_length]
        dagger = DAgger(base.clone(**base.chosen_params_), labeller, env,
                        iterations=int(scale.dagger_rounds), steps=env.unwrapped.config.max_episode_steps, rollouts=1,
                        beta=DAGGER_BETA, seed=seed_for(seed, 80)).fit([demo])
        rounds = [closed_loop(env, policy, labeller, seed, scale) for policy in dagger.policies_]
        curves["dagger_balance_s"] = [b for b, _ in rounds]
        curves["dagger_label_rmse"] = [r for _, r in rounds]
        metrics["dagger_samples"] = float(dagger.history_[-1]["samples"])
    env.close()
    trial_seconds = float(scale.trial_seconds)
    metrics["balance_s"] = curves["balance_s"][lengths.index(main_length)]
    metrics["balanced_fraction"] = float(np.mean(np.asarray(curves["balance_s"]) >= trial_seconds - 1e-9))
    return {"curves": curves, "metrics": metrics}


# ---------------------------------------------------------------------------------- claims
def _policy_conditions(channel: str = "observed", learners=LEARNERS) -> list[str]:
    return [_condition_name(learner, channel) for learner in learners]


def _main_balance(records: Records, condition: str) -> dict:
    return mean_ci(records.metric(condition, "balance_s"))


def _best(records: Records, conditions: list[str]) -> tuple[str, dict]:
    stats = {c: _main_balance(records, c) for c in conditions}
    name = max(stats, key=lambda c: stats[c]["mean"])
    return name, stats[name]


@claim("dual_dynamic_beats_reactive_closed_loop",
       "A dynamic policy (000) identifies the internal state 001's person uses, so it balances where a reactive one cannot.",
       expected="some dynamic policy balances longer in closed loop (after the dagger_demo_seconds demonstration) than "
                "every reactive one: for each dynamic learner, the two-sided paired t interval over runs of its balance "
                "time minus each reactive learner's wholly above 0, each at level 5 % / the number of dynamic "
                "learners (Bonferroni, so that none is chosen by its sample mean); paired by seed: a seed's "
                "conditions learn from the same demonstration, the same person labelling and the same evaluation "
                "trials")
def dynamic_beats_reactive(records: Records):
    dynamic, d = _best(records, _policy_conditions(learners=DYNAMIC))
    reactive, r = _best(records, _policy_conditions(learners=REACTIVE))
    level = LEVEL / len(DYNAMIC)
    decision = any_of({
        dyn: all_of({rea: compare_means(*records.paired(dyn, rea, "balance_s"), claim="greater", paired=True, level=level)
                     for rea in _policy_conditions(learners=REACTIVE)})
        for dyn in _policy_conditions(learners=DYNAMIC)})
    return decision, {"best_dynamic": dynamic, "dynamic_mean_s": d["mean"], "dynamic_ci": [d["ci_low"], d["ci_high"]],
                      "best_reactive": reactive, "reactive_mean_s": r["mean"], "reactive_ci": [r["ci_low"], r["ci_high"]]}


def _dagger_gain(records: Records, condition: str) -> dict:
    curve = records.curve(condition, "dagger_balance_s")  # (runs, rounds)
    return mean_ci(curve[:, -1] - curve[:, 0])


@claim("dual_dagger_improves", "DAgger (Ross et al. 2011) corrects a reactive policy's compounding errors in closed loop.",
       expected="for each reactive learner, the two-sided 95 % paired t interval over runs of the last DAgger round's "
                "balance time minus round 0's above 0 (level 5 % each; all must hold)")
def dagger_improves(records: Records):
    conditions = _policy_conditions(learners=REACTIVE)
    gains = {c: _dagger_gain(records, c) for c in conditions}
    curves = {c: records.curve(c, "dagger_balance_s") for c in conditions}
    decision = all_of({c: compare_means(curve[:, -1], curve[:, 0], claim="greater", paired=True)
                       for c, curve in curves.items()})
    return decision, {c: {"mean_gain_s": g["mean"], "ci": [g["ci_low"], g["ci_high"]]} for c, g in gains.items()}


def rmse_vs_closed_loop(records: Records, channel: str = "observed", score: str = "rmse") -> dict:
    """Spearman's rho over learners x demonstration lengths between minus the held-out RMSE
    (the median over runs: a policy whose filter diverged has an infinite RMSE) and the mean
    closed-loop balance time (a positive rho: a lower RMSE, a longer balance). ``score``: 000's
    ``"rmse"`` (teacher forcing) or ``"free_run_rmse"``."""
    return _rank_points(_score_curves(records, channel, score))


def _score_curves(records: Records, channel: str, score: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per policy condition, its (runs, demonstration lengths) score and balance-time curves."""
    return {c: (records.curve(c, score), records.curve(c, "balance_s")) for c in _policy_conditions(channel)}


def _rank_points(curves: dict[str, tuple[np.ndarray, np.ndarray]], runs: np.ndarray | None = None) -> dict:
    """``rmse_vs_closed_loop`` of the given curves, over the rows ``runs`` (a bootstrap
    resample, with repeats; every run by default)."""
    rmse, balance, points = [], [], []
    for condition, (scores, balances) in curves.items():
        if runs is not None:
            scores, balances = scores[runs], balances[runs]
        for k, (r, b) in enumerate(zip(np.median(scores, axis=0), balances.mean(axis=0))):
            rmse.append(float(r))
            balance.append(float(b))
            points.append(f"{condition}@{k}")
    varied = len(set(rmse)) > 1 and len(set(balance)) > 1
    rho = _spearman(-np.asarray(rmse), np.asarray(balance)) if varied else float("nan")
    return {"rho": rho, "points": len(points), "rmse": dict(zip(points, rmse)), "balance_s": dict(zip(points, balance))}


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rho; NaN (undefined) when the values are all tied, which makes a bootstrap
    interval NaN and the claim undecided, not decided on the rest."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConstantInputWarning)
        return float(spearmanr(x, y).statistic)


@claim("dual_rmse_predicts_closed_loop",
       "000's one-step score ranks the policies as closed-loop control does (000 scores policies by held-out RMSE).",
       expected=f"Spearman rho between minus the held-out RMSE and the closed-loop balance time over the points "
                f"learner x demonstration length: its two-sided 95 % interval (seeded bootstrap over the runs, each "
                f"resample's points recomputed from its runs, 9999 resamples, percentile (BCa's jackknife "
                f"degenerates for a rank correlation), seed 0) above {SPEARMAN_MIN} (level 5 %; {SPEARMAN_MIN}: "
                f"issue 18's 'Spearman rho > 0.5')")
def rmse_predicts_closed_loop(records: Records):
    result = rmse_vs_closed_loop(records)
    if not np.isfinite(result["rho"]):
        raise ValueError("Spearman rho is undefined: the held-out RMSE or the balance time is the same at every point")
    # The runs are the sampling unit (the points are their medians and means); a seed's conditions share
    # its demonstration, so a resample keeps each run's row across every condition.
    curves = _score_curves(records, "observed", "rmse")
    n_runs = len(next(iter(curves.values()))[0])
    interval = bootstrap_interval((np.arange(n_runs),), lambda rows: _rank_points(curves, rows.astype(int))["rho"],
                                  seed=0, method="percentile")
    decision = compare_by_interval(interval, SPEARMAN_MIN, claim="greater", statistic=result["rho"],
                                   test=f"seeded bootstrap over {n_runs} runs (9999 resamples, percentile, seed 0) "
                                        f"95 % interval of Spearman rho over {result['points']} points against "
                                        f"{SPEARMAN_MIN:g}")
    return decision, result


def aggregates(records: Records) -> dict:
    """Per condition: balance time after the main demonstration, the fraction of demonstration
    lengths whose policy balanced every trial; per policy condition the held-out RMSE per length
    and DAgger's gain; the RMSE-vs-closed-loop ranking for both channels."""
    out: dict = {"by_condition": {}}
    for condition in records.conditions:
        block = {"balance_s": _main_balance(records, condition),
                 "balance_s_by_length": records.curve(condition, "balance_s").mean(axis=0).tolist()}
        if condition in _POLICY_CONDITIONS:
            for score in ("rmse", "free_run_rmse"):
                block[f"median_{score}_by_length"] = np.median(records.curve(condition, score), axis=0).tolist()
            block["dagger_balance_s"] = records.curve(condition, "dagger_balance_s").mean(axis=0).tolist()
            block["dagger_gain_s"] = _dagger_gain(records, condition)
        out["by_condition"][condition] = block
    out["spearman_vs_closed_loop"] = {f"{score}_{channel}": rmse_vs_closed_loop(records, channel, score)["rho"]
                                      for score in ("rmse", "free_run_rmse") for channel in CHANNELS}
    return out


# The learner table's scores: after the dagger_demo_seconds demonstration, and DAgger's last round.
TABLE_CURVES = ("rmse", "nrmse", "free_run_rmse", "label_rmse")
TABLE_MEDIANS = ("rmse", "nrmse", "free_run_rmse")  # as the aggregates: a diverged filter's error swamps a mean


def _at_main_demonstration(records: Records, condition: str, curve: str) -> np.ndarray:
    """Per run, ``curve``'s value for the policy fitted on the dagger_demo_seconds demonstration."""
    return records.curve(condition, curve)[:, _lengths(records).index(_main_length(records))]


def learner_table(records: Records) -> list[dict]:
    added = [c for c in records.experiment.added_conditions if records.of(c.name)]
    rows = []
    for name, source, condition in [(n, "lab", n) for n in LEARNERS] + [(c.name, c.learner, c.name) for c in added]:
        if not records.of(condition):
            continue
        scores = {"balance_s": records.metric(condition, "balance_s"),
                  **{curve: _at_main_demonstration(records, condition, curve) for curve in TABLE_CURVES}}
        if all("dagger_balance_s" in r["curves"] for r in records.of(condition)):
            scores["dagger_balance_s"] = records.curve(condition, "dagger_balance_s")[:, -1]
        rows.append(learner_row(name, source, scores, medians=TABLE_MEDIANS))
    return rows


# --------------------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _lengths(records: Records) -> list[float]:
    scale = records.of(records.conditions[0])[0]["scale"]
    return [float(s) for s in EXPERIMENT.scales[scale].params["demo_seconds"]]


def _main_length(records: Records) -> float:
    scale = records.of(records.conditions[0])[0]["scale"]
    return float(EXPERIMENT.scales[scale].params["dagger_demo_seconds"])


RMSE_AXIS_CAP = 100.0  # RMSE over the mean baseline's: above it a filter has diverged


def _median_bars(values_per_bar) -> tuple[np.ndarray, np.ndarray]:
    """Medians over runs and their (2, n) error bars to the order-statistic 95 % CI's ends."""
    stats = [median_ci(v) for v in values_per_bar]
    medians = np.array([s["median"] for s in stats])
    err = np.array([[m - s["median_ci_low"], s["median_ci_high"] - m] for m, s in zip(medians, stats)]).T
    return medians, np.where(np.isfinite(err), err, 0.0)


def figure_bars(records: Records, out_dir):
    """After the main demonstration, per learner and action channel: the held-out RMSE over the
    mean baseline's, teacher-forced (000's score) and free-running (the policy on its own
    outputs), medians over runs (a diverged filter's error is unbounded) on a log axis; and the
    closed-loop balance time (mean and 95 % CI over runs), the recipe and the person beside."""
    plt = _plt()
    main = _lengths(records).index(_main_length(records))
    fig, (ax_rmse, ax_balance) = plt.subplots(1, 2, figsize=(13.0, 4.4), dpi=120)
    x = np.arange(len(LEARNERS))
    bars = (("observed", "rmse", "tab:blue", "observed actions, teacher-forced"),
            ("observed", "free_run_rmse", "lightsteelblue", "observed actions, free-running"),
            ("commanded", "rmse", "dimgray", "commanded actions, teacher-forced"),
            ("commanded", "free_run_rmse", "silver", "commanded actions, free-running"))
    for k, (channel, score, colour, label) in enumerate(bars):
        names = _policy_conditions(channel)
        baseline = [records.curve(c, "rmse")[:, main] / records.curve(c, "nrmse")[:, main] for c in names]
        medians, err = _median_bars([records.curve(c, score)[:, main] / b for c, b in zip(names, baseline)])
        above = medians > RMSE_AXIS_CAP  # a diverged filter: drawn at the cap, marked
        ax_rmse.bar(x + (k - 1.5) * 0.2, np.minimum(medians, RMSE_AXIS_CAP), width=0.2,
                    yerr=np.where(above, 0.0, err), capsize=2, color=colour, label=label)
        for xi in (x + (k - 1.5) * 0.2)[above]:
            ax_rmse.text(xi, RMSE_AXIS_CAP, "diverged", rotation=90, ha="center", va="top", fontsize=6)
    groups = ((-0.27, _policy_conditions("observed"), main, "tab:blue", "actions observed from vision"),
              (0.0, [f"{n}_ideal_servo" for n in LEARNERS], 0, "tab:olive", "observed, ideal servo (investigation)"),
              (0.27, _policy_conditions("commanded"), main, "dimgray", "commanded actions (investigation)"))
    for offset, names, column, colour, label in groups:
        means, err = ci_error_bars([mean_ci(records.curve(c, "balance_s")[:, column]) for c in names])
        ax_balance.bar(x + offset, means, width=0.27, yerr=err, capsize=3, color=colour, alpha=0.85, label=label)
    for k, (name, colour) in enumerate((("recipe", "tab:green"), ("demonstrator", "tab:orange"))):
        means, err = ci_error_bars([mean_ci(records.curve(name, "balance_s")[:, main])])
        ax_balance.bar([len(LEARNERS) + k], means, width=0.4, yerr=err, capsize=3, color=colour, alpha=0.85,
                       label="001's recipe" if name == "recipe" else "the person")
    ax_rmse.set_xticks(x, LEARNERS)
    ax_rmse.set_yscale("log")
    ax_rmse.set_ylim(top=RMSE_AXIS_CAP * 1.5)
    ax_balance.set_xticks(np.arange(len(LEARNERS) + 2), list(LEARNERS) + ["recipe", "person"])
    ax_rmse.axhline(1.0, color="k", lw=0.8, ls=":")
    ax_rmse.set(title="held-out RMSE of the expected action (median over runs)", ylabel="RMSE / mean baseline's")
    ax_balance.set(title=f"closed loop after a {_main_length(records):g} s demonstration", ylabel="balance time per trial (s)")
    for ax in (ax_rmse, ax_balance):
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return [save_figure(fig, out_dir / "rmse_and_balance.png")]


def _curve_panel(ax, records: Records, names, curve: str, xs, styles, median: bool = False, cap: float = np.inf):
    """Mean and 95 % CI over runs per x (or the median and its order-statistic CI); values
    above ``cap`` (a diverged filter's) drawn at it with an open marker."""
    for name, (colour, ls) in zip(names, styles):
        data = records.curve(name, curve)
        if median:
            stats = [median_ci(data[:, j]) for j in range(data.shape[1])]
            centre = np.array([s["median"] for s in stats])
            low, high = (np.array([s[key] for s in stats]) for key in ("median_ci_low", "median_ci_high"))
        else:
            stats = [mean_ci(data[:, j]) for j in range(data.shape[1])]
            centre = np.array([s["mean"] for s in stats])
            low = np.array([s["ci_low"] if np.isfinite(s["ci_low"]) else s["mean"] for s in stats])
            high = np.array([s["ci_high"] if np.isfinite(s["ci_high"]) else s["mean"] for s in stats])
        above = centre > cap
        centre, low, high = np.minimum(centre, cap), np.minimum(low, cap), np.minimum(high, cap)
        ax.plot(xs, centre, color=colour, ls=ls, marker="o", label=name)
        if above.any():
            ax.plot(np.asarray(xs)[above], centre[above], ls="none", marker="o", mfc="white", color=colour)
        ax.fill_between(xs, low, np.where(np.isfinite(high), high, centre), color=colour, alpha=0.12)


_COLOURS = {"ridge": "tab:blue", "kernel": "tab:cyan", "n4sid": "tab:red", "hsepsr": "tab:purple"}


def _styles(names):
    return [(_COLOURS[n.split("_")[0]], "-" if n in LEARNERS else "--") for n in names]


def figure_dagger(records: Records, out_dir):
    """Closed-loop balance time per DAgger round (0: the demonstration alone), per learner."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    names = _policy_conditions("observed") + _policy_conditions("commanded")
    rounds = records.curve(names[0], "dagger_balance_s").shape[1]
    _curve_panel(ax, records, names, "dagger_balance_s", np.arange(rounds), _styles(names))
    ax.set(title="DAgger, the person labelling (dashed: commanded actions)", xlabel="DAgger round",
           ylabel="balance time per trial (s)")
    ax.set_xticks(np.arange(rounds))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return [save_figure(fig, out_dir / "dagger.png")]


def figure_data_efficiency(records: Records, out_dir):
    """Closed-loop balance time (mean, 95 % CI) and held-out RMSE (median, order-statistic CI)
    as the demonstration grows."""
    from matplotlib.ticker import NullFormatter

    plt = _plt()
    lengths = _lengths(records)
    fig, (ax_balance, ax_rmse) = plt.subplots(1, 2, figsize=(12.0, 4.4), dpi=120)
    names = _policy_conditions("observed") + _policy_conditions("commanded")
    _curve_panel(ax_balance, records, names + ["recipe", "demonstrator"], "balance_s", lengths,
                 _styles(names) + [("tab:green", "-"), ("tab:orange", ":")])
    _curve_panel(ax_rmse, records, names, "nrmse", lengths, _styles(names), median=True, cap=RMSE_AXIS_CAP)
    ax_balance.set(title="closed loop", xlabel="demonstration (s)", ylabel="balance time per trial (s)", xscale="log")
    ax_rmse.set(title="held-out RMSE, teacher-forced (open marker: diverged)",
                xlabel="demonstration (s)", ylabel="RMSE / mean baseline's (median over runs)", xscale="log",
                yscale="log", ylim=(None, RMSE_AXIS_CAP * 1.5))
    for ax in (ax_balance, ax_rmse):
        ax.set_xticks(lengths, [f"{s:g}" for s in lengths])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return [save_figure(fig, out_dir / "data_efficiency.png")]


def _interval(stat: dict, digits: int) -> str:
    return f"{stat['mean']:.{digits}f} [{stat['ci_low']:.{digits}f}, {stat['ci_high']:.{digits}f}]"


def _balance_text(stat: dict, seconds: float) -> str:
    """How long a condition balances (its mean over runs), for the README."""
    return f"balances {stat['mean']:.1f} s on average" if stat["mean"] < seconds - 1e-9 else f"balances {seconds:g} s"


def readme_paragraph(metrics: dict) -> str:
    """README's arm-pole-dual paragraph, every number read from ``metrics`` (metrics.json)."""
    claims = {c["id"]: c for c in metrics["claims"]}
    tally = claims_tally(metrics["claims"], owner="")
    scale, jobs, block = metrics["scale"], metrics["jobs"], metrics["metrics"]
    by_condition = block["by_condition"]
    complete = jobs["ok"] == jobs["total"] and not jobs["failed"] and not metrics["runs"]["reduced"]
    records = (f"All {jobs['ok']} {scale['name']}-scale records are in" if complete
               else f"{jobs['ok']} of {jobs['total']} {scale['name']}-scale records are in")
    dynamic = claims["dual_dynamic_beats_reactive_closed_loop"]["measured"]
    best = max(("best_dynamic", "dynamic_mean_s"), ("best_reactive", "reactive_mean_s"),
               key=lambda pair: dynamic[pair[1]])[0]
    best = dynamic[best]
    kind = "a dynamic" if best == dynamic["best_dynamic"] else "a reactive"
    label = {"n4sid": "N4SID", "hsepsr": "HSE-PSR"}  # the rest are named as they are
    best_d, best_r = ({"mean": dynamic[f"{kind_}_mean_s"], "ci_low": dynamic[f"{kind_}_ci"][0],
                       "ci_high": dynamic[f"{kind_}_ci"][1]} for kind_ in ("dynamic", "reactive"))
    dagger_d = by_condition[dynamic["best_dynamic"]]
    dagger = claims["dual_dagger_improves"]["measured"]

    def change(name: str) -> str:
        low, high = dagger[name]["ci"]
        return "raises" if low > 0 else "lowers" if high < 0 else "does not clearly change"

    lowered = [n for n in dagger if change(n) == "lowers"]
    dagger_reactive = (f", while it lowers {' and '.join(label.get(n, n) for n in lowered)}'s balance" if lowered else
                       ", and it lowers no reactive learner's balance")
    rounds, gain = len(dagger_d["dagger_balance_s"]) - 1, dagger_d["dagger_gain_s"]
    ranking = claims["dual_rmse_predicts_closed_loop"]
    rho = ranking["measured"]["rho"]
    interval = ranking["decision"]["interval"] if ranking["decision"] else None
    held_at = (f", its 95 % bootstrap interval [{interval[0]:.2f}, {interval[1]:.2f}] holding {SPEARMAN_MIN:g}"
               if interval and None not in interval else "")
    ranks = {"holds": f"000's held-out RMSE ranks the policies as the closed loop does (Spearman rho {rho:.2f})",
             "fails": f"000's held-out RMSE does not rank the policies as the closed loop does (Spearman rho {rho:.2f})",
             "undecided": f"Whether 000's held-out RMSE ranks the policies as the closed loop does is undecided "
                          f"(Spearman rho {rho:.2f}{held_at})"}[ranking["verdict"]]
    trial = scale["trial_seconds"]
    commanded = by_condition["n4sid_commanded"]["balance_s"]
    references = [by_condition[c]["balance_s"] for c in ("recipe", "demonstrator")]
    every = all(s["ci_low"] >= trial - 1e-9 for s in [commanded, *references])
    demo = scale["dagger_demo_seconds"]
    tail = (f"N4SID on the commands balances {trial:g} s from a {demo:g} s demonstration in every run, as do the "
            f"recipe and the person" if every else
            f"N4SID on the commands {_balance_text(commanded, trial)} from a {demo:g} s demonstration, the recipe "
            f"{_balance_text(references[0], trial)} and the person {_balance_text(references[1], trial)}")
    return (
        f"**`arm-pole-dual`** (beyond both papers, issue 18): 000's policy learners on 001's arm-held pole, from the "
        f"robot's vision channel alone (the delayed blob measurements; the fingertip's acceleration observed from them "
        f"as the action): held-out RMSE, teacher-forced and free-running, closed-loop balance time, DAgger with the "
        f"person labelling, and demonstrations of {min(scale['demo_seconds']):g}-{max(scale['demo_seconds']):g} s; "
        f"001's recipe and the person as references, and each learner on the commanded actions as an investigation. "
        f"{records}; {tally}. From the vision "
        f"channel the best policy is {label.get(best, best)}'s, {kind} one: {_interval(best_d, 1)} s per trial "
        f"after {demo:g} s of demonstration, against the best reactive one's {_interval(best_r, 2)} s "
        f"({label.get(dynamic['best_reactive'], dynamic['best_reactive'])}), and DAgger takes its mean to "
        f"{dagger_d['dagger_balance_s'][-1]:.1f} s by round {rounds} (its paired gain over round 0, "
        f"{_interval(gain, 1)} s, {'is' if gain['ci_low'] > 0 else 'is not'} clear of 0){dagger_reactive}. "
        f"{ranks}. {tail}. "
        f"`arm-pole-gain-margin` below measures why the vision channel's copy does not."
    )


EXPERIMENT = Experiment(
    name="arm-pole-dual",
    figure="beyond 000 and 001",
    description=(
        "000's policy learners on 001's arm-held pole: reactive (ridge, kernel) and dynamic (N4SID, HSE-PSR) policies "
        "identified from a modelled person's demonstration as the robot's delayed vision records it (actions: the "
        "fingertip's acceleration observed from vision), scored by held-out RMSE and by driving the arm in closed "
        "loop, with DAgger and growing demonstrations; 001's model-based recipe and the person as references."
    ),
    conditions=CONDITIONS,
    scales={
        # One demonstration length: the quick check's cost is mostly HSE-PSR's cross-validated fits.
        "quick": Scale("quick", seeds=1, params={"demo_seconds": [3.0], "dagger_demo_seconds": 3.0,
                                                 "test_seconds": 2.0, "trial_seconds": 2.0, "eval_trials": 1,
                                                 "dagger_rounds": 1}),
        "full": Scale("full", seeds=10, params={"demo_seconds": [10.0, 30.0, 60.0, 120.0], "dagger_demo_seconds": 30.0,
                                                "test_seconds": 60.0, "trial_seconds": BALANCED_SECONDS,
                                                "eval_trials": 2, "dagger_rounds": 3}),
    },
    run=run,
    figures=(figure_bars, figure_dagger, figure_data_efficiency),
    claims=(dynamic_beats_reactive, dagger_improves, rmse_predicts_closed_loop),
    aggregates=aggregates,
    summary=readme_paragraph,
    # lab run arm-pole-dual --learner: a policy condition on the observed channel, as the claims' main ones
    learner_params={"kind": "policy", "channel": "observed"},
    learner_table=learner_table,
    golden=GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic simulation, vision noise, people and learners; only "
                                                     "float summation order may differ"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
