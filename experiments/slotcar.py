"""000 §4.1, Fig. 2: learning the slotcar's speed policy from the IMU's yaw rate and the previous
command, and (beyond the paper) letting every learned policy drive the car.

One job is one run of 000's protocol: the overhead-camera expert drives ``steps`` control
steps at 10 Hz (000: 5000) from a random place on the lap; the first half trains, the second
tests. Each learner sees what 000's learners saw, the gyro's yaw rate and the executed
commands (the env's observation reduced to ``gyro_z``); hyperparameters given as "auto" are
chosen by time-blocked cross-validation on the training half only. The score is 000's: the
RMSE of the expected action on the test half against the expert's (teacher forcing), also
divided by the mean baseline's.

Beyond the paper, in the same job:

- **Replay drift** (Fig. 2B): the expert's executed commands replayed open loop, another draw
  of the imprecision (supply noise, bumps), from the same start. Over sliding 10 s windows the
  correlation of the replay's arc position with the expert's; the drift time is the first
  window below 0.5 (or the replay's de-slot).
- **Closed loop**: each learned policy drives from the start of the test half for
  ``closed_loop_steps``, seeing only what its learner saw, while the expert labels every state
  it visits; a de-slotted car is put back in the slot where it came off and drives on.
  Recorded: laps, de-slots, the time to the first de-slot, the mean lap time over the
  expert's in the demonstration, and the command RMSE against the labels.
- **DAgger** (Ross et al. 2011) for ``ridge`` and ``hsepsr`` with the camera expert as labeller:
  the same closed-loop numbers for each round's policy (curves ``dagger_<metric>_<learner>``,
  round 0 being the policy fitted on the demonstration alone).
"""

from __future__ import annotations

import functools
import sys

import gymnasium as gym
import numpy as np

import lab
from lab.data import Trajectory
from lab.domains.slotcar.constants import CONTROL_RATE_HZ, TRACK, TRACK_LENGTH
from lab.domains.slotcar.experts import camera_driver
from lab.envs.selection import select_observations
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim, mean_ci
from lab.harness.aggregate import learner_rows
from lab.harness.experiment import verdict_counts
from lab.harness.readme import claims_tally, number_word
from lab.harness.plots import ci_error_bars, save_figure
from lab.harness.stats import Decision, all_of, compare_mean_to, compare_means, compare_rate
from lab.learners import DAgger
from lab.learners.policy_id.evaluation import closed_loop_score, expected_action_rmse
from lab.learners.policy_id.external import make_learner, takes_targets
from lab.learners.policy_id.registry import DYNAMIC, POLICY_LEARNERS, REACTIVE, make_policy_learner
from lab.policy import Policy
from lab.rollout import rollout

LEARNERS = POLICY_LEARNERS
DAGGER_LEARNERS = ("ridge", "hsepsr")
LEARNERS_SEE = ("gyro_z",)  # 000: the learners' observation is the IMU's yaw rate
DRIFT_WINDOW_S = 10.0
DRIFT_CORRELATION = 0.5  # issue 15: "falls below 0.5"
DAGGER_ROLLOUTS = 5
DATASET_ID = "lab/slotcar-camera-driver-v0"
CLOSED_LOOP_METRICS = ("laps", "deslots", "first_deslot_s", "lap_time_ratio", "command_rmse")


class Replay(Policy):
    """Commands a recorded sequence, whatever it sees (open loop)."""

    def __init__(self, actions: np.ndarray):
        self.actions, self.k = np.asarray(actions, dtype=np.float64), 0

    def reset(self) -> None:
        self.k = 0

    def act(self, observation) -> np.ndarray:
        action = self.actions[min(self.k, len(self.actions) - 1)]
        self.k += 1
        return action.copy()


def yaw_rate_env(**config) -> gym.Env:
    """The slotcar as 000's learners see it: the observation is the gyro's yaw rate alone."""
    return select_observations(lab.make("slotcar", **config), LEARNERS_SEE)


def _part(traj: Trajectory, start: int, stop: int, name: str) -> Trajectory:
    return Trajectory(t=traj.t[start:stop], observations=traj.observations[start:stop],
                      actions=traj.actions[start:stop], states=traj.states[start:stop], name=name)


def arc_progress(states: np.ndarray) -> np.ndarray:
    """Unwrapped arc position (m) along the lap of each state's guide (x, y)."""
    s = TRACK.project(states[:, :2])[0]
    return s[0] + np.concatenate([[0.0], np.cumsum(TRACK.arc_step(s[:-1], s[1:]))])


def drift_time(expert_s: np.ndarray, replay_s: np.ndarray, dt: float) -> tuple[float, list[float]]:
    """The first time (s) the correlation of the arc positions (wrapped to the lap) over a
    ``DRIFT_WINDOW_S`` window falls below ``DRIFT_CORRELATION``; the replay's end if it
    de-slotted first (it is shorter); inf if neither. Also the correlation per window."""
    window = int(round(DRIFT_WINDOW_S / dt))
    n = min(len(expert_s), len(replay_s))
    a_all, b_all = np.mod(expert_s[:n], TRACK_LENGTH), np.mod(replay_s[:n], TRACK_LENGTH)
    correlations = []
    for start in range(0, n - window + 1, window):
        a, b = a_all[start:start + window], b_all[start:start + window]
        correlations.append(float(np.corrcoef(a, b)[0, 1]) if a.std() > 0 and b.std() > 0 else 0.0)
    below = [i for i, c in enumerate(correlations) if c < DRIFT_CORRELATION]
    if below:
        return below[0] * window * dt, correlations
    return (n * dt if len(replay_s) < len(expert_s) else float("inf")), correlations


def closed_loop(policy, env, expert, *, steps: int, seed: int, start_state, expert_lap_s: float) -> dict:
    """``policy`` drives for ``steps`` control steps from ``start_state`` while ``expert`` labels
    every state it visits. A car that de-slots is put back in the slot where it came off, at
    rest, as a race marshal would, and the policy restarts there (its filter reset); the
    de-slots are counted and the run goes on until ``steps`` steps have been driven in all.
    ``first_deslot_s``: the time driven before the first de-slot (the run's length if none),
    the run as it would end without the marshal."""
    unwrapped = env.unwrapped
    remaining, state, restarts = steps, start_state, 0
    metres, squared_error, deslots, first_deslot_s = 0.0, 0.0, 0, steps * unwrapped.dt
    while remaining > 0:
        score = closed_loop_score(env, policy, expert, steps=remaining, seeds=[seed + restarts],
                                  with_expert_returns=False, options={"state": state})
        traj = score.trajectories[0]
        progress = arc_progress(traj.states)
        metres += float(progress[-1] - progress[0])
        squared_error += score.rmse**2 * traj.T
        remaining -= traj.T
        if score.terminated:
            if not deslots:
                first_deslot_s = (steps - remaining) * unwrapped.dt
            deslots += 1
            state = unwrapped.task.state_on_slot(float(np.mod(progress[-1], TRACK_LENGTH)))
        restarts += 1
    laps = metres / TRACK_LENGTH
    return {"laps": laps, "deslots": float(deslots), "first_deslot_s": first_deslot_s, "command_rmse": float(np.sqrt(squared_error / steps)),
            "lap_time_ratio": (steps * unwrapped.dt / laps) / expert_lap_s if laps > 0 else float("inf")}


def _learners(condition: Condition, seed: int) -> tuple[dict, tuple[str, ...]]:
    """The condition's learners, unfitted, by name (the mean first: every RMSE is normalised by
    it) and those DAgger runs for: 000's five and DAgger for ``DAGGER_LEARNERS``, or the mean and
    a user's learner (``lab run slotcar --learner``), with DAgger when it can fit labels."""
    spec = condition.params.get("learner")
    if spec is None:
        return {name: make_policy_learner(name, seed) for name in LEARNERS}, DAGGER_LEARNERS
    learner = make_learner(spec, seed, condition.params.get("window", 1))
    return {"mean": make_policy_learner("mean", seed), condition.name: learner}, (
        (condition.name,) if takes_targets(learner) else ())


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    steps, loop_steps = int(scale.steps), int(scale.closed_loop_steps)
    env = yaw_rate_env(start_spread=TRACK_LENGTH, max_episode_steps=max(steps, loop_steps))
    dt = env.unwrapped.dt
    expert = camera_driver(env, seed=seed)
    demo = rollout(env, expert, steps=steps, seed=seed, name="expert")
    metrics: dict[str, float] = {"expert_deslotted": float(demo.T < steps)}
    if demo.T < steps:  # the expert itself came off: the run has no test half
        return {"metrics": metrics}
    half = steps // 2
    train, test = _part(demo, 0, half, "train"), _part(demo, half, steps, "test")
    expert_s = arc_progress(demo.states)
    expert_lap_s = (steps * dt) / ((expert_s[-1] - expert_s[0]) / TRACK_LENGTH)
    metrics["expert_lap_s"] = expert_lap_s

    # 000's comparison: teacher-forced expected actions on the test half.
    learners, dagger_learners = _learners(condition, seed)
    fitted, arrays = {}, {"test_command": test.actions[:, 0].tolist()}
    for name, learner in learners.items():
        learner.fit(train)
        fitted[name] = learner
        metrics[f"rmse_{name}"] = expected_action_rmse(learner, test)
        arrays[f"predicted_{name}"] = learner.predict_actions(test)[:, 0].tolist()
    for name in learners:
        metrics[f"nrmse_{name}"] = metrics[f"rmse_{name}"] / metrics["rmse_mean"]

    if "learner" not in condition.params:
        # Fig. 2B: the expert's commands replayed open loop from the same start under another draw
        # of the imprecision (another seed for the noise).
        replay = rollout(env, Replay(demo.actions), steps=steps,
                         seed=seed + 20_000, options={"state": demo.states[0]}, name="replay")
        metrics["replay_drift_s"], correlations = drift_time(expert_s, arc_progress(replay.states), dt)
        metrics["replay_deslotted"] = float(replay.T < steps)
        arrays.update(replay_command=replay.actions[:, 0].tolist(), replay_correlation=correlations,
                      expert_arc=np.mod(expert_s, TRACK_LENGTH).tolist(),
                      replay_arc=np.mod(arc_progress(replay.states), TRACK_LENGTH).tolist())

    # Beyond the paper: each learned policy drives from the start of the test half (a user's
    # learner is compared with the lab's, the mean baseline with nothing).
    start = demo.states[half]
    loop_seed = seed + 10_000  # the noise of the closed-loop runs: the same for every learner
    driven = list(learners) if "learner" not in condition.params else [condition.name]
    for name in driven:
        for key, value in closed_loop(fitted[name], env, expert, steps=loop_steps, seed=loop_seed, start_state=start,
                                      expert_lap_s=expert_lap_s).items():
            metrics[f"closed_{key}_{name}"] = value
    curves = {}
    for name in dagger_learners:
        # The hyperparameters cross-validation chose on the training half, fixed for every round
        # (refitting them on each round's aggregate cost 5x the rest of the job). Each round
        # drives DAGGER_ROLLOUTS rollouts from random places on the lap (the env's start
        # spread), a closed-loop run's worth of steps in all, so that a policy that de-slots
        # early still brings back a useful amount of labelled data.
        learner = fitted[name].clone(**fitted[name].chosen_params_)
        dagger = DAgger(learner, expert, env, iterations=int(scale.dagger_rounds), rollouts=DAGGER_ROLLOUTS,
                        steps=max(1, loop_steps // DAGGER_ROLLOUTS), seed=loop_seed).fit([train])
        curves[f"dagger_rollout_rmse_{name}"] = list(dagger.errors_)
        # Every round's policy driven as the others were: the same start, noise and length.
        # Round 0 is the learner fitted on the demonstration alone, already measured above.
        rounds = [{key: metrics[f"closed_{key}_{name}"] for key in CLOSED_LOOP_METRICS}]
        rounds += [closed_loop(policy, env, expert, steps=loop_steps, seed=loop_seed, start_state=start,
                               expert_lap_s=expert_lap_s) for policy in dagger.policies_[1:]]
        for key in CLOSED_LOOP_METRICS:
            curves[f"dagger_{key}_{name}"] = [r[key] for r in rounds]
            metrics[f"dagger_{key}_{name}"] = rounds[-1][key]
    return {"metrics": metrics, "curves": curves, "arrays": arrays}


CONDITION = "demonstration"
CONDITIONS = (Condition(CONDITION, {}),)
# The learner table's scores (metrics.json "learners", REPORT.md): 000's, then closed loop and DAgger's last round.
TABLE_SCORES = ("rmse", "nrmse", "closed_laps", "closed_deslots", "closed_command_rmse", "dagger_laps",
                "dagger_deslots", "dagger_command_rmse")


def learner_table(records: Records) -> list[dict]:
    return learner_rows(records, LEARNERS, CONDITION, TABLE_SCORES)


def _paired_lower(records: Records, worse: str, better: str) -> dict:
    """Mean and CI over runs of ``rmse_worse - rmse_better`` (paired by run)."""
    return mean_ci(records.metric(CONDITION, f"rmse_{worse}") - records.metric(CONDITION, f"rmse_{better}"))


def _rmse_greater(records: Records, worse: str, better: str) -> Decision:
    """Whether ``worse``'s test RMSE is above ``better``'s: the paired t interval over runs (both
    learners are fitted and scored on each run's same demonstration)."""
    return compare_means(records.metric(CONDITION, f"rmse_{worse}"), records.metric(CONDITION, f"rmse_{better}"),
                         claim="greater", paired=True)


@claim("slotcar_dynamic_beat_reactive",
       "Both dynamic policies (N4SID, HSE-PSR) predict the expert's action on the test half better than both "
       "reactive ones (ridge, kernel regression)",
       expected="for each of the 4 reactive-dynamic pairs, the two-sided 95 % paired t interval over runs of "
                "RMSE(reactive) - RMSE(dynamic) above 0 (level 5 % each; all four must hold)")
def dynamic_beat_reactive(records: Records):
    pairs = {f"{r}-{d}": _paired_lower(records, r, d) for r in REACTIVE for d in DYNAMIC}
    decision = all_of({f"{r}-{d}": _rmse_greater(records, r, d) for r in REACTIVE for d in DYNAMIC})
    return decision, {k: {"mean": p["mean"], "ci_low": p["ci_low"]} for k, p in pairs.items()}


@claim("slotcar_hsepsr_beats_n4sid", "HSE-PSR's test RMSE is lower than N4SID's",
       expected="two-sided 95 % paired t interval over runs of RMSE(N4SID) - RMSE(HSE-PSR) above 0 (level 5 %)")
def hsepsr_beats_n4sid(records: Records):
    return _rmse_greater(records, "n4sid", "hsepsr"), _paired_lower(records, "n4sid", "hsepsr")


@claim("slotcar_all_beat_mean", "Every learner beats the mean baseline",
       expected="for each learner, the two-sided 95 % t interval over runs of its RMSE / the mean baseline's below "
                "1 (level 5 % each; all must hold)")
def all_beat_mean(records: Records):
    learned = [name for name in LEARNERS if name != "mean"]
    ratios = {name: mean_ci(records.metric(CONDITION, f"nrmse_{name}")) for name in learned}
    decision = all_of({name: compare_mean_to(records.metric(CONDITION, f"nrmse_{name}"), 1.0, claim="less")
                       for name in learned})
    return decision, ratios


@claim("slotcar_replay_drifts",
       "Replaying the expert's commands open loop loses phase with the expert's run (000 Fig. 2B)",
       expected="most runs drift (the 10 s-window correlation of arc position falls below 0.5, or the replay "
                "de-slots, within the run): the two-sided 95 % Clopper-Pearson interval of the share of runs that "
                "drift above 0.5 (level 5 %)")
def replay_drifts(records: Records):
    drift = records.metric(CONDITION, "replay_drift_s")
    drifted = np.isfinite(drift)
    # How each run lost phase: its arc positions decorrelated, or the replay came off first.
    decorrelated = sum(min(r["arrays"]["replay_correlation"], default=1.0) < DRIFT_CORRELATION
                       for r in records.of(CONDITION))
    decision = compare_rate(int(drifted.sum()), int(drift.size), 0.5, claim="greater")
    return decision, {"runs_drifted": f"{int(drifted.sum())}/{drift.size}",
                      "median_drift_s": float(np.median(drift)) if drifted.any() else None,
                      "runs_decorrelated_before_deslot": f"{decorrelated}/{drift.size}",
                      "runs_replay_deslotted": f"{int(records.metric(CONDITION, 'replay_deslotted').sum())}/{drift.size}"}


def aggregates(records: Records) -> dict:
    """Per learner: test RMSE and its ratio to the mean baseline; closed-loop laps, de-slots,
    lap-time ratio and command RMSE; the same after DAgger (mean and CI over runs)."""
    out = {}
    for name in LEARNERS:
        block = {key: mean_ci(records.metric(CONDITION, f"{key}_{name}")) for key in ("rmse", "nrmse")}
        for key in CLOSED_LOOP_METRICS:
            block[f"closed_{key}"] = mean_ci(records.metric(CONDITION, f"closed_{key}_{name}"))
            if name in DAGGER_LEARNERS:
                block[f"dagger_{key}"] = mean_ci(records.metric(CONDITION, f"dagger_{key}_{name}"))
        out[name] = block
    out["expert_lap_s"] = mean_ci(records.metric(CONDITION, "expert_lap_s"))
    out["one_step_vs_closed_loop"] = one_step_vs_closed_loop(records)
    return out


def one_step_vs_closed_loop(records: Records) -> dict:
    """Does 000's one-step score rank the policies as driving them does? Per run, Spearman's
    rank correlation over the five learners between the test RMSE and each closed-loop
    measure (command RMSE, laps, de-slots, time to the first de-slot); mean and CI over runs."""
    from scipy.stats import spearmanr

    rmse = np.stack([records.metric(CONDITION, f"rmse_{n}") for n in LEARNERS], axis=1)
    out = {}
    for key in ("command_rmse", "laps", "deslots", "first_deslot_s"):
        closed = np.stack([records.metric(CONDITION, f"closed_{key}_{n}") for n in LEARNERS], axis=1)
        rho = [spearmanr(a, b).statistic for a, b in zip(rmse, closed) if np.ptp(a) > 0 and np.ptp(b) > 0]
        out[f"spearman_rmse_vs_{key}"] = mean_ci(np.asarray(rho, dtype=np.float64))
    return out


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_replay(records: Records, out_dir):
    """Fig. 2B: the arc positions of the expert's run and of its commands replayed open loop,
    for the run whose replay lasted longest, and each 10 s window's correlation of the two."""
    plt = _plt()
    runs = records.of(CONDITION)
    record = max(runs, key=lambda r: len(r["arrays"]["replay_arc"]))
    arrays, metrics = record["arrays"], record["metrics"]
    dt = 1.0 / CONTROL_RATE_HZ
    expert_arc, replay_arc = np.asarray(arrays["expert_arc"]), np.asarray(arrays["replay_arc"])
    n = min(len(expert_arc), max(len(replay_arc) + 200, 600))
    t = np.arange(n) * dt
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    top.plot(t, expert_arc[:n], color="black", lw=1.0, label="expert run")
    top.plot(t[:len(replay_arc)], replay_arc[:n], color="tab:green", lw=1.0, label="its commands replayed")
    came_off = metrics["replay_deslotted"] and len(replay_arc) < n
    if came_off:
        top.plot(t[len(replay_arc) - 1], replay_arc[-1], "x", color="tab:red", ms=9, mew=2, label="replay de-slots")
    top.set_ylabel("arc position (m)")
    top.legend(loc="upper right", fontsize=8)
    corr = np.asarray(arrays["replay_correlation"])
    bottom.plot((np.arange(len(corr)) + 0.5) * DRIFT_WINDOW_S, corr, "o-", color="tab:green")
    bottom.axhline(DRIFT_CORRELATION, color="gray", ls="--", lw=0.8)
    bottom.set_ylim(min(0.0, float(corr.min(initial=1.0))) - 0.05, 1.05)
    bottom.set_ylabel(f"arc-position correlation\n({DRIFT_WINDOW_S:g} s windows)")
    bottom.set_xlabel("time (s)")
    bottom.set_xlim(0, t[-1])
    how = "de-slotted" if came_off else f"correlation below {DRIFT_CORRELATION}"
    fig.suptitle(f"000 Fig. 2B: the replayed commands lose phase (seed {record['seed']}, the longest replay: "
                 f"{how} at {metrics['replay_drift_s']:.1f} s; median over runs "
                 f"{float(np.median(records.metric(CONDITION, 'replay_drift_s'))):.1f} s)", fontsize=10)
    return [save_figure(fig, out_dir / "fig2b_replay_drift.png")]


def figure_prediction(records: Records, out_dir):
    """Fig. 2C: predicted vs the expert's action over 30 s of the test half, best learner."""
    plt = _plt()
    best = min((n for n in LEARNERS if n != "mean"), key=lambda n: float(np.mean(records.metric(CONDITION, f"rmse_{n}"))))
    arrays = records.of(CONDITION)[0]["arrays"]
    truth, predicted = np.asarray(arrays["test_command"]), np.asarray(arrays[f"predicted_{best}"])
    n = min(300, truth.size)
    t = np.arange(n) / CONTROL_RATE_HZ
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(t, truth[:n], color="black", lw=1.2, label="expert (true policy)")
    ax.plot(t, predicted[:n], color="tab:red", lw=1.0, label=f"{best} (expected action)")
    ax.set_xlabel("time into the test half (s)")
    ax.set_ylabel("command (0-255)")
    ax.legend(fontsize=8)
    ax.set_title(f"000 Fig. 2C: the best learned policy ({best}) on held-out data, run 0")
    return [save_figure(fig, out_dir / "fig2c_prediction.png")]


def figure_comparison(records: Records, out_dir):
    """Fig. 2D: test RMSE of each learner, mean and 95 % CI over runs."""
    plt = _plt()
    stats = [mean_ci(records.metric(CONDITION, f"rmse_{n}")) for n in LEARNERS]
    means, err = ci_error_bars(stats)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    colours = ["gray", "tab:blue", "tab:blue", "tab:orange", "tab:orange"]
    ax.bar(LEARNERS, means, yerr=np.nan_to_num(err), capsize=4, color=colours)
    ax.set_ylabel("test RMSE of the expected command (counts)")
    ax.set_title(f"000 Fig. 2D: reactive (blue) vs dynamic (orange), {stats[0]['n']} runs")
    return [save_figure(fig, out_dir / "fig2d_comparison.png")]


def figure_closed_loop(records: Records, out_dir):
    """Beyond the paper: each learned policy driving the car over the test half's duration
    (laps, de-slots, time to the first, lap time and command RMSE against the expert's labels), beside the same
    after DAgger; and DAgger's rounds (mean and 95 % CI over runs)."""
    plt = _plt()
    panels = (("laps", "laps in the test duration"), ("deslots", "de-slots (car put back each time)"),
              ("first_deslot_s", "time to the first de-slot (s)"), ("lap_time_ratio", "mean lap time / expert's"),
              ("command_rmse", "command RMSE vs expert labels"))
    fig, axes = plt.subplots(2, len(panels), figsize=(18, 6.5))
    x = np.arange(len(LEARNERS))
    for ax, (key, label) in zip(axes[0], panels):
        for offset, prefix, colour, names in ((-0.2, "closed", "tab:gray", LEARNERS), (0.2, "dagger", "tab:purple", DAGGER_LEARNERS)):
            xs = np.array([LEARNERS.index(n) for n in names]) + offset
            means, err = ci_error_bars([mean_ci(records.metric(CONDITION, f"{prefix}_{key}_{n}")) for n in names])
            ax.bar(xs, means, width=0.4, yerr=np.nan_to_num(err), capsize=3, color=colour,
                   label="fitted on the demonstration" if prefix == "closed" else "after DAgger")
        ax.set_xticks(x, LEARNERS, fontsize=8)
        ax.set_title(label, fontsize=9)
        if key == "lap_time_ratio":
            ax.axhline(1.0, color="black", lw=0.8, ls="--")
    axes[0][0].legend(fontsize=7)
    for ax, (key, label) in zip(axes[1], panels):
        for name, colour in zip(DAGGER_LEARNERS, ("tab:blue", "tab:orange")):
            curve = records.curve(CONDITION, f"dagger_{key}_{name}")  # (runs, rounds)
            stats = [mean_ci(curve[:, r]) for r in range(curve.shape[1])]
            rounds = np.arange(curve.shape[1])
            ax.plot(rounds, [st["mean"] for st in stats], marker="o", color=colour, label=name)
            ax.fill_between(rounds, [st["ci_low"] for st in stats], [st["ci_high"] for st in stats], color=colour, alpha=0.2)
        ax.set_xlabel("DAgger round (0: demonstration only)")
        ax.set_xticks(rounds)
        ax.set_title(label, fontsize=9)
    axes[1][0].legend(fontsize=7)
    fig.suptitle(f"Beyond 000: the learned policies driving the car ({records.metric(CONDITION, 'rmse_mean').size} runs)")
    return [save_figure(fig, out_dir / "closed_loop.png")]


@functools.lru_cache(maxsize=2)
def _demonstration_again(seed: int, steps: int) -> tuple[gym.Env, Trajectory]:
    """Run ``seed``'s demonstration again in the slotcar as it observes (the whole IMU): the
    same code and seed drive the same run (the learners' view only drops columns)."""
    env = lab.make("slotcar", start_spread=TRACK_LENGTH, max_episode_steps=steps)
    return env, rollout(env, camera_driver(env, seed=seed), steps=steps, seed=seed, name=f"expert-seed{seed}")


def _first_run_demonstration(records: Records) -> tuple[gym.Env, Trajectory]:
    """The first run's demonstration, run again, checked against the commands its record holds."""
    record = records.of(CONDITION)[0]
    steps = int(EXPERIMENT.scales[record["scale"]].steps)
    env, demo = _demonstration_again(int(record["seed"]), steps)
    if not np.array_equal(demo.actions[steps // 2:, 0], np.asarray(record["arrays"]["test_command"])):
        raise RuntimeError(f"the demonstration of seed {record['seed']} did not come out as recorded "
                           "(the code or versions differ from the record's): recompute the records")
    return env, demo


def dataset(records: Records, out_dir):
    """The first run's demonstration (all IMU channels, states, executed commands) as a Minari
    dataset ``DATASET_ID`` under ``minari/`` (``MINARI_DATASETS_PATH=<that folder>`` for
    ``minari.load_dataset``, or ``lab.data.from_minari(DATASET_ID, data_path=...)``)."""
    from lab.data import to_minari
    from lab.rollout import demonstrations_from

    env, demo = _first_run_demonstration(records)
    demos = demonstrations_from(env, [demo], source="expert:camera-driver")
    to_minari(demos, DATASET_ID, data_path=out_dir / "minari", overwrite=True)
    return [out_dir / "minari" / DATASET_ID]


def figure_track(records: Records, out_dir):
    """Fig. 2A's setting: the overhead camera's view with the expert's first lap of run 0
    drawn on it, coloured by speed, and the speed along the lap beside the planned profile."""
    from lab.domains.slotcar.physics import overhead_camera

    plt = _plt()
    env, demo = _first_run_demonstration(records)
    width, height = 960, 540
    view = lab.make("slotcar", render_mode="rgb_array", render_width=width, render_height=height)
    view.reset(options={"state": demo.states[0]})
    frame = view.render()
    view.close()
    s = arc_progress(demo.states)
    lap = s - s[0] <= TRACK_LENGTH
    speed = np.hypot(demo.states[:, 7], demo.states[:, 8])
    pixels = overhead_camera(env, width, height).pixels(np.column_stack([demo.states[lap, :2], np.zeros(int(lap.sum()))]))
    fig, (left, right) = plt.subplots(1, 2, figsize=(14, 4.2), gridspec_kw={"width_ratios": [1.6, 1], "wspace": 0.3})
    left.imshow(frame)
    dots = left.scatter(pixels[:, 0], pixels[:, 1], c=speed[lap], s=6, cmap="viridis")
    fig.colorbar(dots, ax=left, label="speed (m/s)", fraction=0.03)
    left.set_axis_off()
    left.set_title("the overhead camera's view, the expert's first lap of run 0", fontsize=9)
    profile = camera_driver(env).profile
    right.plot(profile.positions, profile.speeds, color="black", lw=1.0, label="planned (CasADi minimum lap time)")
    right.scatter(np.mod(s, TRACK_LENGTH), speed, s=2, color="tab:green", alpha=0.3, label="driven (all of run 0)")
    right.set_xlabel("arc position (m)")
    right.set_ylabel("speed (m/s)")
    right.legend(fontsize=8)
    right.set_title(f"the speed along the lap (expert lap {records.metric(CONDITION, 'expert_lap_s')[0]:.2f} s)",
                    fontsize=9)
    return [save_figure(fig, out_dir / "fig2a_track.png")]


_LABEL = {"n4sid": "N4SID", "hsepsr": "HSE-PSR"}  # the rest are named as they are
_PROSE = {"kernel": "the kernel regressor"}  # a learner's name inside a sentence, where it differs


def _count(fraction: str) -> tuple[int, int]:
    """A claim's ``"k/n"`` count as (k, n)."""
    k, n = fraction.split("/")
    return int(k), int(n)


def _runs(k: int, n: int) -> str:
    return "every run" if k == n else f"{k} of {n} runs"


def readme_paragraph(metrics: dict) -> str:
    """README's slotcar paragraph, every number read from ``metrics`` (metrics.json)."""
    held, n_claims = verdict_counts(metrics["claims"])["holds"], len(metrics["claims"])
    claims = {c["id"]: c["measured"] for c in metrics["claims"]}
    runs, scale = metrics["runs"]["per_condition"][CONDITION], metrics["scale"]
    block = metrics["metrics"]
    learned = [n for n in LEARNERS if n != "mean"]

    def label(name: str) -> str:
        return _LABEL.get(name, name)

    def prose(name: str) -> str:
        return _PROSE.get(name, label(name))

    def mean(name: str, key: str) -> float:
        return block[name][key]["mean"]

    nrmse = {n: block[n]["nrmse"] for n in learned}
    separated = all(nrmse[a]["ci_high"] < nrmse[b]["ci_low"] or nrmse[b]["ci_high"] < nrmse[a]["ci_low"]
                    for i, a in enumerate(learned) for b in learned[i + 1:])
    scores = ", ".join(f"{nrmse[n]['mean']:.3f} ({label(n)})" for n in learned[:-1])
    scores += f" and {nrmse[learned[-1]]['mean']:.3f} ({label(learned[-1])})"

    replay = claims["slotcar_replay_drifts"]
    drifted, n_replays = _count(replay["runs_drifted"])
    by_deslot = drifted - _count(replay["runs_decorrelated_before_deslot"])[0]
    how = "always" if by_deslot == drifted else f"in {by_deslot} of them"

    best = min(learned, key=lambda n: nrmse[n]["mean"])
    others = [n for n in learned if n != best]
    slower = sorted((n for n in others if mean(n, "closed_lap_time_ratio") > mean(best, "closed_lap_time_ratio")),
                    key=lambda n: -mean(n, "closed_lap_time_ratio"))
    slower_paces = ", ".join(f"{prose(n)} ({mean(n, 'closed_lap_time_ratio'):.2f}x)" for n in slower)
    pace = f"slower than all but {slower_paces}" if slower else f"the slowest of the {number_word(len(learned))}"
    worse = [n for n in others if mean(n, "closed_command_rmse") > mean(best, "closed_command_rmse")]
    worse_names = " and ".join(f"{prose(n)}'s" for n in worse)
    error = f"the largest after {worse_names}" if worse else f"the largest of the {number_word(len(learned))}"
    rest = ", ".join(f"{label(n)} {mean(n, 'closed_command_rmse'):.0f}"
                     for n in sorted(others, key=lambda n: -mean(n, "closed_command_rmse")))
    rho = block["one_step_vs_closed_loop"]["spearman_rmse_vs_command_rmse"]
    inverted = rho["ci_high"] < 0

    seconds = scale["closed_loop_steps"] / CONTROL_RATE_HZ
    lowered = all(mean(n, "dagger_command_rmse") < mean(n, "closed_command_rmse") for n in DAGGER_LEARNERS)
    pace_after = [mean(n, "dagger_lap_time_ratio") for n in DAGGER_LEARNERS]
    first_after = [mean(n, "dagger_first_deslot_s") for n in DAGGER_LEARNERS]
    deslots_after = (", ".join(f"{label(n)} {mean(n, 'dagger_deslots'):.0f}" for n in DAGGER_LEARNERS)
                     + f" times in {seconds:g} s, "
                     + " and ".join(f"{mean(n, 'dagger_deslots') / mean(n, 'dagger_laps'):.1f}"
                                    for n in DAGGER_LEARNERS)
                     + " times a lap")
    return (
        f"**`{metrics['experiment']}`** ({metrics['figure']}): the overhead-camera expert's speed policy learned "
        f"from the yaw rate and the previous command by 000's {number_word(len(LEARNERS))} learners; beyond the paper, "
        f"every learned policy drives the car (a de-slotted car is put back and drives on) and DAgger relabels its "
        f"rollouts. Over {runs} runs of {scale['steps']} steps "
        + (f"all {number_word(n_claims)} of 000's claims hold" if held == n_claims
           else claims_tally(metrics["claims"], owner="000's"))
        + f": test RMSE of the expected command relative to the mean baseline's is {scores}, "
        f"{'each pair separated by its 95 % CI' if separated else 'not every pair separated by its 95 % CI'}; "
        f"replaying the expert's commands open loop loses phase in {_runs(drifted, n_replays)} (median "
        f"{replay['median_drift_s']:.1f} s), {how} by de-slotting before the arc positions decorrelate. "
        f"Driving, the ranking {'inverts' if inverted else 'does not carry over'}: over the {seconds:g} s test "
        f"duration {label(best)}, the best predictor, laps at {mean(best, 'closed_lap_time_ratio'):.2f}x the "
        f"expert's lap time with {mean(best, 'closed_deslots'):.1f} de-slots, {pace}, and its command error against "
        f"the expert's labels is {error} ({mean(best, 'closed_command_rmse'):.0f} counts; {rest}), while the mean "
        f"baseline's constant command laps at {mean('mean', 'closed_lap_time_ratio'):.2f}x with "
        f"{mean('mean', 'closed_deslots'):.1f} de-slots. Per run, Spearman's rank correlation of one-step RMSE with "
        f"closed-loop command RMSE is {rho['mean']:.2f} [{rho['ci_low']:.2f}, {rho['ci_high']:.2f}]"
        + (": one-step RMSE does not predict closed-loop quality here. " if inverted else ". ")
        + f"DAgger ({scale['dagger_rounds']} rounds) {'lowers' if lowered else 'changes'} the command RMSE ("
        + ", ".join(f"{label(n)} {mean(n, 'closed_command_rmse'):.0f} → {mean(n, 'dagger_command_rmse'):.0f}"
                    for n in DAGGER_LEARNERS)
        + f") and brings the pace to {min(pace_after):.2f}-{max(pace_after):.2f}x, but the policies then de-slot "
        f"again and again ({deslots_after}; first de-slot after {min(first_after):.1f}-{max(first_after):.1f} s). "
        f"Our reading is "
        f"that a policy seeing only the yaw rate, which shows a curve once the car is in it, can learn from the "
        f"expert's labels to add supply but not where to brake, so it arrives at the curves too fast."
    )


EXPERIMENT = Experiment(
    name="slotcar",
    figure="000 Fig. 2",
    description=(
        "The overhead-camera expert drives the slotcar for 5000 steps at 10 Hz; mean, ridge and kernel "
        "regression (reactive: previous command and yaw rate) and N4SID and HSE-PSR (dynamic: filtering the "
        "history) learn its policy from the first half and are scored on the second by the RMSE of the expected "
        "command, as in 000. Beyond the paper: the expert's commands replayed open loop, every learned policy "
        "driving the car in closed loop, and DAgger with the camera expert as labeller."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=2, params={"steps": 600, "closed_loop_steps": 300, "dagger_rounds": 1}),
        "full": Scale("full", seeds=10, params={"steps": 5000, "closed_loop_steps": 2500, "dagger_rounds": 3}),
    },
    run=run,
    figures=(figure_track, figure_replay, figure_prediction, figure_comparison, figure_closed_loop, dataset),
    claims=(dynamic_beat_reactive, hsepsr_beats_n4sid, all_beat_mean, replay_drifts),
    aggregates=aggregates,
    golden_arrays=("replay_correlation",),  # replay_drifts reads it
    summary=readme_paragraph,
    learner_params={},  # lab run slotcar --learner: a condition of its own, scored as the built-in one
    learner_table=learner_table,
    golden=GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic simulation and fits; only float summation "
                                                     "order may differ"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
