"""Pole balancing on an anthropomorphic arm (001 §2.3, Figures 5-6).

The 7-DoF arm balances a pole on its fingertip, seeing it through 60 Hz stereo vision 117 ms
late (``lab/ArmPole-v0``); commands are fingertip accelerations, executed inexactly by the
arm's servo. A modelled person (``lab.domains.arm_pole.experts``) gives a 30 s demonstration,
recorded as the robot sees it. 001's recipe (``lab.learners.lqr.predictive.PredictiveLQR``):
the pole's model learned incrementally with RFWR from the demonstration, with u = x_dd observed
from vision; the policy from the Riccati solution of the learned model (Eq. 6); a Kalman
predictor across the delay. A learning run is ``trials`` trials of up to ``trial_seconds``
(001: "aborted after successful balancing of 60 seconds"); the model keeps learning from every
trial. Each run has its own pole (the five of ``constants.POLES`` in turn), person and robot.

Conditions:

- ``scratch``: no demonstration; the learner explores until its model is usable.
- ``demo``: 001's recipe after the demonstration. Its run 0 then balances for
  ``hour_seconds`` more (001: "for over an hour").
- ``demo_policy_regression``: a linear policy regressed from the demonstration, the time
  alignment of measurement and past commands chosen by validation (001 §2.3), run unchanged.
- ``demo_no_predictor``: the recipe acting on the filtered delayed estimate as if current.
- ``demo_augmented_state``: the state augmented with the last 7 commands (001's other option).
- ``demo_commanded_u``: the model learned with the commanded u instead of u = x_dd observed.
- ``demo_full_state_model`` (an investigation): the model's inputs are 001's listed mapping
  (x, x_dot, theta, theta_dot, u) instead of Eq. (7)'s structure (theta, theta_dot, u), which
  the other conditions use (the pole's motion does not depend on where the fingertip is).

Choices where 001 is silent (also in the constants below): the cost Q = diag(10, 0, 50, 0) per
axis and R = 0.01 (the modelled people's middle weights); scratch explores with Gaussian
commands of 1 m/s^2 until a model is usable, then acts on it; a person's demonstration that
drops the pole is given again (001 recorded a successful 30 s one); the fast vision path
(``lab run arm-pole --set vision=rendered`` renders and tracks both eyes instead: ~25x slower).
"""

from __future__ import annotations

import sys

import numpy as np

from lab.data import Trajectory
from lab.domains.arm_pole import ArmPoleConfig, constants, person
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim, mean_ci
from lab.harness.plots import learning_curves
from lab.harness.readme import claims_tally
from lab.harness.stats import compare_counts, compare_means, compare_median_to, compare_rate, observed
from lab.learners.lqr.lagged_policy import LaggedLinearPolicy
from lab.rollout import rollout
from lab_experiments._arm_pole import (BALANCED_SECONDS, DEMO_SECONDS, make_env, measured_view, recipe_learner,
                                       run_setup, seed_for, trial)

ONE_TRIAL_FRACTION = 0.9  # issue 17: ">= 90 % of learning runs"
SCRATCH_MIN_TRIALS = 5  # issue 17: "the median run needs >= 5 trials"
# A person who drops the pole demonstrates again (001's people gave 30 s of balancing); the cap only stops one
# who cannot. 5 stopped run 22's person, who needs 7, once the full scale went to 40 runs (issue 40).
MAX_DEMO_ATTEMPTS = 20
SMOOTHING = 3  # trials in the figure's moving average (001: "smoothed average")

CONDITIONS = (
    Condition("scratch", {"demo": False, "learner": "model", "delay_handling": "predict", "command_source": "observed"}),
    Condition("demo", {"demo": True, "learner": "model", "delay_handling": "predict", "command_source": "observed"}),
    Condition("demo_policy_regression", {"demo": True, "learner": "regression"}),
    Condition("demo_no_predictor", {"demo": True, "learner": "model", "delay_handling": "ignore",
                                    "command_source": "observed"}),
    Condition("demo_augmented_state", {"demo": True, "learner": "model", "delay_handling": "augment",
                                       "command_source": "observed"}),
    Condition("demo_commanded_u", {"demo": True, "learner": "model", "delay_handling": "predict",
                                   "command_source": "commanded"}),
    # Investigation: 001's listed mapping (x, x_dot, theta, theta_dot, u) -> (x_dd, theta_dd)
    # instead of Eq. (7)'s structure (theta, theta_dot, u).
    Condition("demo_full_state_model", {"demo": True, "learner": "model", "delay_handling": "predict",
                                        "command_source": "observed", "model_inputs": "full"}),
)


def demonstration(setup: dict, seed: int, vision: str = "fast") -> tuple[Trajectory, int]:
    """A person's 30 s demonstration as the robot records it (``lab.rollout``: the person sees
    the blobs), and the attempts it took: a trajectory of the learners' view of the same frames
    (``measured``) and the commands the servo was given."""
    env = make_env(setup, DEMO_SECONDS, vision=vision)
    for attempt in range(1, MAX_DEMO_ATTEMPTS + 1):
        demonstrator = person(env, seed=setup["person_seed"] + attempt - 1)
        recording = rollout(env, demonstrator, steps=env.unwrapped.config.max_episode_steps,
                            seed=seed_for(seed, 100 + attempt))
        if not recording.info["terminated"]:
            env.close()
            return measured_view(recording, setup["pole_length"], name="person"), attempt
    raise RuntimeError(f"run {seed}: the person dropped the pole in {MAX_DEMO_ATTEMPTS} demonstrations")


def make_learner(condition: Condition, env, seed: int):
    if condition.learner == "regression":
        base = env.unwrapped
        return LaggedLinearPolicy(dt=base.dt, action_limit=float(base.action_space.high[0]))
    return recipe_learner(env, seed, command_source=condition.command_source, delay_handling=condition.delay_handling,
                          model_inputs=condition.params.get("model_inputs", "pole"))


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    setup = run_setup(seed)
    env = make_env(setup, float(scale.trial_seconds), vision=scale.vision)
    learner = make_learner(condition, env, seed)
    metrics: dict[str, float] = {"pole_length": setup["pole_length"], "pole_mass": setup["pole_mass"]}
    if condition.demo:
        demo, attempts = demonstration(setup, seed, scale.vision)
        metrics["demo_attempts"] = float(attempts)
        learner.fit(demo)
        if condition.learner == "regression":
            metrics.update(regression_lag=float(learner.lag_), regression_past_commands=float(learner.past_commands_),
                           regression_condition_number=learner.condition_number_)
    balance = []
    for t in range(int(scale.trials)):
        seconds, _ = trial(env, learner, seed_for(seed, 1000 + t), setup["pole_length"])
        balance.append(seconds)
    target = float(scale.trial_seconds)
    successes = [t + 1 for t, s in enumerate(balance) if s >= target - 1e-9]
    metrics.update(
        first_trial_balance_s=balance[0],
        first_trial_balanced=float(balance[0] >= target - 1e-9),
        trials_to_balance=float(successes[0]) if successes else float("nan"),
        balanced_trials=float(len(successes)),
    )
    if condition.learner == "model":
        for axis, name in enumerate("xy"):
            J = learner.slopes(axis)
            metrics[f"learned_theta_gain_{name}"] = float(J[1, 2]) if J is not None else float("nan")  # g / l
            metrics[f"learned_u_gain_{name}"] = float(J[1, 4]) if J is not None else float("nan")  # -1 / l
            metrics[f"learned_x_gain_{name}"] = float(J[1, 0]) if J is not None else float("nan")  # 0 in Eq. (7)
        metrics["true_theta_gain"] = constants.GRAVITY / (2 * setup["pole_length"] / 3)
    if condition.name == "demo":  # run 0 balances on for an hour; the others record none
        metrics.update(hour_balanced_s=float("nan"), hour_dropped=float("nan"))
        if seed == 0:
            hour_env = make_env(setup, float(scale.hour_seconds), vision=scale.vision)
            seconds, dropped = trial(hour_env, learner, seed_for(seed, 9999), setup["pole_length"])
            metrics.update(hour_balanced_s=seconds, hour_dropped=float(dropped))
            hour_env.close()
    env.close()
    return {"curves": {"balance_s": balance}, "metrics": metrics}


# ---------------------------------------------------------------------------------- claims
def _fraction_first(records: Records, condition: str) -> float:
    return float(np.mean(records.metric(condition, "first_trial_balanced")))


def _runs_balanced(records: Records, condition: str) -> int:
    """Runs that balanced a whole trial in any of their trials."""
    return int(np.sum(records.metric(condition, "balanced_trials") > 0))


def _mean_balance_by_seed(records: Records, condition: str) -> dict[int, float]:
    """Each run's mean balance time over its trials, by seed."""
    return {r["seed"]: float(np.mean(r["curves"]["balance_s"])) for r in records.of(condition)}


@claim("arm_demo_one_trial", "With a 30 s demonstration the robot learns to balance in one single trial (001 §2.3).",
       expected=f"the share of `demo` runs that balance the whole first trial above {ONE_TRIAL_FRACTION:g} (issue "
                f"17: '>= {ONE_TRIAL_FRACTION:.0%} of learning runs'): its two-sided 95 % Clopper-Pearson interval "
                "wholly above (level 5 %)")
def demo_one_trial(records: Records):
    balanced = records.metric("demo", "first_trial_balanced")
    fraction = _fraction_first(records, "demo")
    decision = compare_rate(int(np.sum(balanced)), int(balanced.size), ONE_TRIAL_FRACTION, claim="greater")
    return decision, {"fraction": fraction, "runs": len(records.of("demo"))}


@claim("arm_scratch_many_trials", "Without a demonstration it takes about 10-20 trials to balance reliably (001 §2.3).",
       expected=f"the median `scratch` run needs at least {SCRATCH_MIN_TRIALS} trials (issue 17) to first balance a "
                f"whole trial: the two-sided 95 % order-statistic interval of the median wholly above "
                f"{SCRATCH_MIN_TRIALS - 0.5:g} (trials are integers; a run that never balances counts as one trial "
                "more than its run had; level 5 %)")
def scratch_many_trials(records: Records):
    trials = records.metric("scratch", "trials_to_balance")
    n_trials = len(records.curve("scratch", "balance_s")[0])
    censored = np.where(np.isfinite(trials), trials, n_trials + 1)  # never: beyond the last trial
    median = float(np.median(censored))
    decision = compare_median_to(censored, SCRATCH_MIN_TRIALS - 0.5, claim="greater")
    return decision, {"median": median, "min": float(censored.min()), "max": float(censored.max()),
                      "never": int(np.sum(~np.isfinite(trials))), "trials": n_trials}


@claim("arm_hour_long", "The learned controller balanced for over an hour without a drop (001 Fig. 6 caption).",
       expected="observed: run 0 of `demo` balances hour_seconds (3600 s at full scale) without a drop (an "
                "existence claim one run shows, as 001's one run did)")
def hour_long(records: Records):
    seconds = records.metric("demo", "hour_balanced_s")
    dropped = records.metric("demo", "hour_dropped")
    finite = np.isfinite(seconds)
    if not finite.any():
        raise ValueError("no hour-long run recorded")
    balanced_s, held = float(seconds[finite][0]), bool(dropped[finite][0] == 0)
    test = (f"run 0 of demo balanced {balanced_s:g} s without a drop" if held
            else f"run 0 of demo dropped the pole after {balanced_s:g} s")
    return observed(held, test=test, statistic=balanced_s), {"balanced_s": balanced_s}


@claim("arm_delay_needs_prediction", "Delayed vision needs a state-predictive controller (001 §2.3).",
       expected="without the Kalman predictor the same recipe balances less: the two-sided 95 % paired t interval of "
                "mean balance time (`demo` - `demo_no_predictor`, a run's mean over its trials) wholly above 0 "
                "(level 5 %); paired, because a seed gives both conditions the same pole, robot, person, "
                "demonstration and trial seeds")
def delay_needs_prediction(records: Records):
    with_, without = _mean_balance_by_seed(records, "demo"), _mean_balance_by_seed(records, "demo_no_predictor")
    seeds = sorted(set(with_) & set(without))
    decision = compare_means([with_[s] for s in seeds], [without[s] for s in seeds], claim="greater", paired=True)
    with_ci, without_ci = mean_ci(list(with_.values())), mean_ci(list(without.values()))
    return decision, {"predict_mean_s": with_ci["mean"], "no_predictor_mean_s": without_ci["mean"],
                      "predict_ci": [with_ci["ci_low"], with_ci["ci_high"]],
                      "no_predictor_ci": [without_ci["ci_low"], without_ci["ci_high"]]}


@claim("arm_policy_regression_unreliable",
       "A policy regressed from a teacher with internal state is easily non-stabilising (001 §2.3).",
       expected="fewer runs of `demo_policy_regression` than of `demo` ever balance a whole trial: Barnard's exact "
                "test of the two counts, two-sided at level 5 %, the rates' order giving the direction")
def policy_regression_unreliable(records: Records):
    regression, recipe = _runs_balanced(records, "demo_policy_regression"), _runs_balanced(records, "demo")
    decision = compare_counts(regression, len(records.of("demo_policy_regression")), recipe, len(records.of("demo")),
                              claim="less")
    return decision, {"regression_runs": regression, "recipe_runs": recipe, "runs": len(records.of("demo"))}


@claim("arm_observed_command_needed",
       "A model learned with the commanded u could not be learned reliably; u = x_dd observed from vision remedied it (001 §2.3).",
       expected="fewer runs of `demo_commanded_u` than of `demo` balance the whole first trial: Barnard's exact test "
                "of the two counts, two-sided at level 5 %, the rates' order giving the direction")
def observed_command_needed(records: Records):
    commanded = int(np.sum(records.metric("demo_commanded_u", "first_trial_balanced")))
    observed_u = int(np.sum(records.metric("demo", "first_trial_balanced")))
    decision = compare_counts(commanded, len(records.of("demo_commanded_u")), observed_u, len(records.of("demo")),
                              claim="less")
    return decision, {"commanded_u_runs": commanded, "observed_u_runs": observed_u, "runs": len(records.of("demo"))}


def aggregates(records: Records) -> dict:
    return {"runs_balancing_first_trial": {c: int(np.sum(records.metric(c, "first_trial_balanced")))
                                           for c in records.conditions},
            "runs_ever_balancing": {c: _runs_balanced(records, c) for c in records.conditions}}


def figure_balance(records: Records, out_dir):
    return [learning_curves(records, "balance_s", out_dir / "fig6_balance_time.png", smoothing=SMOOTHING,
                            title=f"Pole balancing on the arm (001 Fig. 6): smoothed over {SMOOTHING} trials",
                            ylabel="balance time per trial (s)", hline=None)]


VIDEO_SECONDS = 12.0


def video(records: Records, out_dir):
    """Run 0 of ``demo`` learned again (its demonstration and model are deterministic), then
    ``VIDEO_SECONDS`` of a trial (the scale's ``video_seconds`` if it has one): both eyes' frames with the tracked blobs and their recent
    tracks (what the rendered vision path finds), and an outside view (MP4, real time)."""
    import cv2

    from lab.domains.arm_pole.vision import track_blobs
    from lab.sim import Renderer, VideoWriter

    record = records.of("demo")[0]
    seed = int(record["seed"])
    setup = run_setup(seed)
    condition = EXPERIMENT.condition("demo")
    seconds = float(EXPERIMENT.scales[record["scale"]].params.get("video_seconds", VIDEO_SECONDS))
    env = make_env(setup, seconds)
    learner = make_learner(condition, env, seed)
    learner.fit(demonstration(setup, seed)[0])
    physics = env.unwrapped.sim.unwrapped
    eye_size, outside_size = (240, 180), (360, 360)
    eyes = Renderer(physics.model, *constants.EYE_FRAME)
    outside = Renderer(physics.model, *outside_size)
    tracks = {eye: [] for eye in constants.EYES}
    path = out_dir / "videos" / "demo_trial.mp4"
    colours = ((60, 220, 60), (230, 60, 230))

    with VideoWriter(path, fps=constants.CONTROL_RATE_HZ) as writer:
        def frame(env_, info):
            panels = []
            for eye in constants.EYES:
                image = eyes.render(physics.data, eye)
                found = track_blobs(image)
                tracks[eye] = (tracks[eye] + [found])[-30:]
                image = np.ascontiguousarray(image)
                for b, colour in enumerate(colours):
                    points = [p[b] for p in tracks[eye] if np.all(np.isfinite(p[b]))]
                    for (u0, v0), (u1, v1) in zip(points, points[1:]):
                        cv2.line(image, (int(u0), int(v0)), (int(u1), int(v1)), colour, 2)
                    if np.all(np.isfinite(found[b])):
                        cv2.circle(image, (int(found[b][0]), int(found[b][1])), 14, (255, 255, 0), 2)
                cv2.putText(image, eye.replace("_", " "), (12, 32), cv2.FONT_HERSHEY_SIMPLEX, 1.0, (255, 255, 255), 2)
                panels.append(cv2.resize(image, eye_size, interpolation=cv2.INTER_AREA))
            view = outside.render(physics.data, "outside")
            cv2.putText(view, f"t = {info['time']:5.2f} s", (12, 32), cv2.FONT_HERSHEY_SIMPLEX, 0.9, (255, 255, 255), 2)
            writer.write(np.concatenate([np.vstack(panels), view], axis=1))

        trial(env, learner, seed_for(seed, 1000), setup["pole_length"], on_step=frame)
    eyes.close()
    outside.close()
    env.close()
    return [path]


def _every_run(stat: dict) -> bool:
    """Whether a metric's summary says every run recorded the same value."""
    binary = stat.get("successes") in (0, stat.get("trials"))  # 0/1 values: none or all are 1
    return stat["ci_low"] == stat["ci_high"] or ("successes" in stat and binary)


def readme_paragraph(metrics: dict) -> str:
    """README's arm-pole paragraph, every number read from ``metrics`` (metrics.json)."""
    claims = {c["id"]: c for c in metrics["claims"]}
    tally = claims_tally(metrics["claims"], owner="001's", noun="claims")
    scale, block = metrics["scale"], metrics["metrics"]
    runs = metrics["runs"]["per_condition"]["demo"]
    first, ever = block["runs_balancing_first_trial"], block["runs_ever_balancing"]
    hour = claims["arm_hour_long"]
    delay = claims["arm_delay_needs_prediction"]["measured"]
    scratch = claims["arm_scratch_many_trials"]
    scratch_verdict = "is undecided" if scratch["verdict"] == "undecided" else scratch["verdict"]
    later = block["demo"]["balanced_trials"]
    later_text = (" and every later trial" if _every_run(later) and later["mean"] == scale["trials"]
                  else f", {later['mean']:.1f} of its {scale['trials']} trials on average")
    hour_text = {"holds": lambda: f"run 0 balances on for {hour['measured']['balanced_s']:.0f} s without a drop",
                 "fails": lambda: "run 0 does not balance on for the hour without a drop",
                 "undecided": lambda: "run 0's hour-long trial is not recorded"}[hour["verdict"]]()
    lag, past = (block["demo_policy_regression"][k] for k in ("regression_lag", "regression_past_commands"))
    alignment = (("no lag" if lag["median"] == 0 else f"a lag of {lag['median']:.0f} steps")
                 + f", the last {past['median']:.0f} commands")
    alignment = (f"one alignment of measurement and past commands in every run ({alignment})"
                 if _every_run(lag) and _every_run(past) else f"its alignment per run ({alignment} in the median run)")
    theta, true = (block["demo_commanded_u"][k]["mean"] for k in ("learned_theta_gain_x", "true_theta_gain"))
    stabilising = ("yet a stabilising policy" if ever["demo_commanded_u"] == runs
                   else f"and a policy that stabilises in {ever['demo_commanded_u']} of {runs} runs")
    trials = scratch["measured"]
    scratch_runs = metrics["runs"]["per_condition"]["scratch"]
    # A run that never balances is counted as one trial past the last: name it, not the count.
    most = trials["max"] if not trials["never"] else max(trials["min"], trials["trials"])
    learns = f"{trials['min']:.0f}-{most:.0f}" if trials["min"] != most else f"{trials['min']:.0f}"
    if trials["never"]:
        learns += f" trials when it learns ({trials['never']} of {scratch_runs} runs never balance a whole trial in " \
                  f"{trials['trials']}), a median {trials['median']:.0f}"
    else:
        learns += " trials"
    full_model = block["demo_full_state_model"]["first_trial_balance_s"]

    def against_recipe(claim_id: str, fewer: str) -> str:
        """How a count claim came out: fewer than the recipe by Barnard's test, more, or no clear difference."""
        c = claims[claim_id]
        p = f"Barnard's p = {c['decision']['p_value']:.2g}" if c["decision"] else "not computable"
        return {"holds": f"{fewer} than the recipe, {p}", "fails": f"more than the recipe, {p}",
                "undecided": f"not clearly fewer than the recipe, {p}"}[c["verdict"]]

    regressed = (f"The regressed policy ever balances a whole trial in {ever['demo_policy_regression']} of {runs} runs "
                 f"({against_recipe('arm_policy_regression_unreliable', 'fewer')}) and the model learned with the "
                 f"commanded u balances the first trial in {first['demo_commanded_u']} of {runs} "
                 f"({against_recipe('arm_observed_command_needed', 'fewer')})")
    return (
        f"**`arm-pole`** (001 Fig. 6): the pole balanced on the arm by 001's recipe (the pole's model learned with "
        f"RFWR from a person's {DEMO_SECONDS:g} s demonstration, u = x_dd observed from vision, the Riccati policy, a "
        f"Kalman predictor across the delay), from scratch, and against a regressed policy, no predictor, a "
        f"delay-augmented state and a model learned with the commanded u. On {runs} runs per condition (each its own "
        f"pole, robot and person; {scale['trials']} trials of up to {scale['trial_seconds']:g} s), tested as the issue "
        f"words them, {tally}. After the person's {DEMO_SECONDS:g} s demonstration 001's recipe balances the whole "
        f"first trial in {first['demo']} of {runs} runs{later_text}, and {hour_text}; without the Kalman predictor the same model "
        f"balances {delay['no_predictor_mean_s']:.2f} s [{delay['no_predictor_ci'][0]:.2f}, "
        f"{delay['no_predictor_ci'][1]:.2f}] on average. {regressed}: the regression's validation chooses {alignment}, and the commanded-u model has "
        f"{'the wrong' if theta * true < 0 else 'the right'} sign of theta_dd / theta on the x axis ({theta:+.1f} "
        f"against {true:+.1f}) {stabilising}. From scratch the robot learns in {learns} (001: 10-20): the "
        f"claim {scratch_verdict}, on a simulated arm far kinder than 001's robot and a model with Eq. (7)'s three "
        f"inputs; with 001's listed five inputs the first trial balances "
        f"{full_model['mean']:.0f} s on average (the whole {scale['trial_seconds']:g} s in "
        f"{first['demo_full_state_model']} of {runs} runs)."
    )


EXPERIMENT = Experiment(
    name="arm-pole",
    figure="001 Fig. 6",
    description=(
        "A 7-DoF arm balances a pole on its fingertip through 117 ms-delayed stereo vision, its commands (fingertip "
        "accelerations) executed inexactly. 001's recipe learns the pole's model with RFWR from a modelled person's "
        "30 s demonstration (u = x_dd observed from vision), takes the Riccati policy of the learned model and "
        "bridges the delay with a Kalman predictor; against learning from scratch, a policy regressed from the "
        "demonstration, no predictor, a delay-augmented state and a model learned with the commanded u."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=1, params={"trials": 2, "trial_seconds": 5.0, "hour_seconds": 10.0,
                                                 "video_seconds": 1.0}),
        # 40 seeds, not 001's 10 curves (issue 40): ">= 90 % of runs" needs at least 36 of 36 to be shown by
        # Clopper-Pearson's 95 % interval, and 9 of 10 against 10 of 10 is no evidence of a difference.
        "full": Scale("full", seeds=40, params={"trials": 15, "trial_seconds": BALANCED_SECONDS, "hour_seconds": 3600.0}),
    },
    run=run,
    figures=(figure_balance, video),
    settings={"vision": "fast"},  # --set vision=rendered: both eyes rendered and tracked at every step
    check_settings=lambda settings: ArmPoleConfig(vision=settings["vision"]),  # the env refuses a vision it has not
    claims=(demo_one_trial, scratch_many_trials, hour_long, delay_needs_prediction, policy_regression_unreliable,
            observed_command_needed),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic simulation, vision noise and learning; only float "
                                                     "summation order may differ"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
