"""000 §4.2, Fig. 3: learning the hawkmoth's steering policy from the images it saw, and
(beyond the paper) letting every learned policy fly the moth.

One job is one run: one forest (the run's seed plants it). In it the modelled moth
(``lab.domains.moth.experts``) flies trials from the centre of the ring, each from its own
start heading and with its own motor noise, until three trials have lasted the full
``trial_seconds`` (000: "For every trial, the moth flew for at least 30s"; a trial that hits a
trunk first is counted and flown again with the next seed, and the collision rate is recorded).
The first two trials train, the third tests (000 Fig. 3B: "The two red paths were used as
training data. The blue path was holdout as test data").

The learners see image features, ``features()`` (column-averaged luminance over two bands and
horizontal image motion over twelve column bins, standardised and projected on their
first principal components), fitted on the two training trials only; then each learner's
hyperparameters given as "auto" are chosen by time-blocked cross-validation on the same two
trials. The score is 000's: the RMSE of the expected rotation on the test trial (teacher
forcing), also divided by the mean baseline's.

Beyond the paper, in the same job: each learned policy flies the moth from the test trial's
start (same heading), seeing only the rendered frames through the same features, for the
trial's length. Recorded: the time flown before a collision (capped at the trial length) and
the path divergence, the mean distance between the policy's position and the moth's own at
the same time over the time the policy flew.
"""

from __future__ import annotations

import functools
import sys

import numpy as np

import lab
from lab.data import Trajectory
from lab.domains.moth import constants as moth_constants
from lab.domains.moth.experts import hawkmoth
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim, mean_ci, proportion_ci
from lab.harness.aggregate import learner_rows
from lab.harness.plots import ci_error_bars, save_figure
from lab.harness.readme import claims_tally
from lab.harness.stats import InsufficientData, all_of, bootstrap_interval, compare_by_interval, compare_means
from lab.learners.features import PCA, ColumnLuminance, Concat, FeaturePolicy, HorizontalMotion, Pipeline, Standardize
from lab.learners.policy_id.evaluation import expected_action_rmse
from lab.learners.policy_id.external import make_learner
from lab.learners.policy_id.registry import POLICY_LEARNERS, make_policy_learner
from lab.rollout import rollout

LEARNERS = POLICY_LEARNERS
TRIALS = 3  # 000: two train, one test
MAX_ATTEMPTS = 12  # trials flown at most per run to get TRIALS full-length ones
EYE = moth_constants.EYE_CAMERA
PCA_COMPONENTS = 10
DATASET_ID = "lab/moth-hawkmoth-v0"
PATH_DECIMALS = 4  # positions kept in the records to 0.1 mm (for the figures)


def features() -> Pipeline:
    """The learners' image features, unfitted (fitted on the training trials of each run)."""
    return Pipeline(Concat(ColumnLuminance(bands=2, columns_per_bin=4), HorizontalMotion(bins=12)), Standardize(),
                    PCA(PCA_COMPONENTS))


def moth_env(forest: int, trial_seconds: float):
    return lab.make("lab/MothFlight-v0", forest_seed=forest, episode_seconds=trial_seconds)


def fly_trials(env, forest: int) -> tuple[list[Trajectory], list[float]]:
    """The moth's first ``TRIALS`` full-length flights in ``forest``'s ``env`` (images kept),
    and the seconds flown in every attempt they took. Attempt ``k`` starts with env seed and
    moth seed ``1000 * forest + k`` (the start heading and the motor noise)."""
    steps = env.unwrapped.config.max_episode_steps
    flights, flown = [], []
    while len(flights) < TRIALS:
        if len(flown) == MAX_ATTEMPTS:
            raise RuntimeError(f"forest {forest}: the moth flew {len(flights)} full trials of "
                               f"{steps * env.unwrapped.dt:g} s in {MAX_ATTEMPTS} attempts")
        seed = 1000 * forest + len(flown)
        trial = rollout(env, hawkmoth(env, seed=seed), steps=steps, seed=seed, name=f"forest{forest}-attempt{seed}")
        flown.append(trial.T * env.unwrapped.dt)
        if trial.T == steps and not trial.info["terminated"]:
            flights.append(trial)
    return flights, flown


def windowed_rmse(predicted: np.ndarray, truth: np.ndarray, window: int) -> list[float]:
    """The RMSE over consecutive windows of ``window`` steps (the last one may be shorter)."""
    error = (np.asarray(predicted) - np.asarray(truth)) ** 2
    return [float(np.sqrt(error[i:i + window].mean())) for i in range(0, error.size, window)]


def _feature_trajectory(pipeline: Pipeline, trial: Trajectory, name: str) -> Trajectory:
    return Trajectory(t=trial.t, observations=pipeline.transform(trial.images[EYE]), actions=trial.actions,
                      states=trial.states, name=name)


def fly_policy(env, policy, start_state: np.ndarray, seed: int) -> Trajectory:
    """``policy`` (on frames) flies in ``env`` from ``start_state`` for the trial's length or
    until it hits a trunk."""
    return rollout(env, policy, steps=env.unwrapped.config.max_episode_steps, seed=seed,
                   options={"state": start_state}, name="closed-loop")


def path_divergence(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance (m) between two paths' positions at the same times, over the shorter."""
    n = min(len(a), len(b))
    return float(np.mean(np.hypot(*(a[:n, :2] - b[:n, :2]).T)))


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    # One env (one compiled forest, one GL context) for every flight of the run: each flight
    # starts with a seeded reset, so it flies as in an env of its own.
    env = moth_env(seed, float(scale.trial_seconds))
    try:
        return _run(env, seed, condition)
    finally:
        env.close()


def _learners(condition: Condition, seed: int) -> tuple[dict, list[str]]:
    """The condition's learners, unfitted, by name (the mean first: every RMSE is normalised by
    it), and those that fly: 000's five, or the mean and a user's learner (``lab run moth
    --learner``), which flies alone."""
    spec = condition.params.get("learner")
    if spec is None:
        return {name: make_policy_learner(name, seed) for name in LEARNERS}, list(LEARNERS)
    learner = make_learner(spec, seed, condition.params.get("window", 1))
    return {"mean": make_policy_learner("mean", seed), condition.name: learner}, [condition.name]


def _run(env, seed: int, condition: Condition) -> dict:
    flights, flown = fly_trials(env, seed)
    train_flights, test_flight = flights[:2], flights[2]
    dt = 1.0 / moth_constants.CONTROL_RATE_HZ
    metrics: dict[str, float] = {"attempts": float(len(flown)), "collision_rate": (len(flown) - TRIALS) / len(flown)}
    metrics["reach_m"] = float(np.mean([np.hypot(*f.states[:, :2].T).max() for f in flights]))
    curves = {"attempt_flown_s": flown}

    pipeline = features().fit([f.images[EYE] for f in train_flights])
    train = [_feature_trajectory(pipeline, f, f"train{i}") for i, f in enumerate(train_flights)]
    test = _feature_trajectory(pipeline, test_flight, "test")
    metrics["pca_explained_variance"] = float(np.sum(pipeline.steps[-1].explained_variance_ratio_))

    arrays = {"test_rotation": test.actions[:, 0].tolist()}
    for i, f in enumerate(flights):
        arrays[f"path_{i}"] = np.round(f.states[:, :2], PATH_DECIMALS).tolist()
    arrays["test_headings"] = np.round(test_flight.states[:, 2], PATH_DECIMALS).tolist()
    arrays["trial_seeds"] = [int(f.info["seed"]) for f in flights]
    learners, flying = _learners(condition, seed)
    fitted = {}
    for name, learner in learners.items():
        learner.fit(train)
        fitted[name] = learner
        metrics[f"rmse_{name}"] = expected_action_rmse(learner, test)
        arrays[f"predicted_{name}"] = learner.predict_actions(test)[:, 0].tolist()
        # Through the test trial, second by second (the golden curves guard these).
        curves[f"test_rmse_{name}"] = windowed_rmse(arrays[f"predicted_{name}"], test.actions[:, 0],
                                                    int(moth_constants.CONTROL_RATE_HZ))
    for name in learners:
        metrics[f"nrmse_{name}"] = metrics[f"rmse_{name}"] / metrics["rmse_mean"]

    # Beyond the paper: each learned policy flies from the test trial's start.
    for name in flying:
        flown = fly_policy(env, FeaturePolicy(pipeline, fitted[name], camera=EYE), test_flight.states[0],
                           int(test_flight.info["seed"]))
        metrics[f"closed_flown_s_{name}"] = flown.T * dt
        metrics[f"closed_collided_{name}"] = float(bool(flown.info.get("terminated", False)))
        metrics[f"closed_divergence_m_{name}"] = path_divergence(flown.states, test_flight.states)
        arrays[f"closed_path_{name}"] = np.round(flown.states[:, :2], PATH_DECIMALS).tolist()
    return {"metrics": metrics, "curves": curves, "arrays": arrays}


CONDITION = "demonstration"
CONDITIONS = (Condition(CONDITION, {}),)
# The learner table's scores (metrics.json "learners", REPORT.md): 000's, then the closed-loop flight.
TABLE_SCORES = ("rmse", "nrmse", "closed_flown_s", "closed_collided", "closed_divergence_m")


def learner_table(records: Records) -> list[dict]:
    return learner_rows(records, LEARNERS, CONDITION, TABLE_SCORES, rates=("closed_collided",))


def _best_learner(records: Records) -> str:
    return min((n for n in LEARNERS if n != "mean"), key=lambda n: float(np.mean(records.metric(CONDITION, f"rmse_{n}"))))


HSEPSR_MARGIN = 0.8  # the claim's "at least 20 % below the next best"


def _mean_ratio(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(a) / np.mean(b))


@claim("moth_hsepsr_best",
       "HSE-PSR has the lowest test RMSE of all learners, at least 20 % below the next best (000: \"The "
       "nonparametric HSE-PSR model is the only approach that is able to learn a reasonably good policy\")",
       expected=f"mean test RMSE over runs, HSE-PSR's over each other learner's: every ratio's two-sided 95 % "
                f"interval (seeded paired bootstrap over runs, 9999 resamples, BCa, seed 0) below {HSEPSR_MARGIN} "
                f"(level 5 %, an intersection-union test, so no runner-up is chosen by its sample mean; 0.8: the "
                f"claim's 'at least 20 % below the next best')")
def hsepsr_best(records: Records):
    means = {n: float(np.mean(records.metric(CONDITION, f"rmse_{n}"))) for n in LEARNERS}
    others = {n: m for n, m in means.items() if n != "hsepsr"}
    runner_up = min(others, key=others.get)
    ratio = means["hsepsr"] / others[runner_up]
    wins = int(np.sum(records.metric(CONDITION, "rmse_hsepsr")
                      < np.min([records.metric(CONDITION, f"rmse_{n}") for n in others], axis=0)))
    hsepsr = records.metric(CONDITION, "rmse_hsepsr")

    def below(other: str):
        rival = records.metric(CONDITION, f"rmse_{other}")
        interval = bootstrap_interval((hsepsr, rival), _mean_ratio, seed=0, paired=True)
        return compare_by_interval(interval, HSEPSR_MARGIN, claim="less", statistic=means["hsepsr"] / means[other],
                                   test=f"seeded paired bootstrap (9999 resamples, BCa, seed 0) 95 % interval of "
                                        f"mean RMSE(hsepsr) / mean RMSE({other}) over {hsepsr.size} runs "
                                        f"against {HSEPSR_MARGIN:g}")

    decision = all_of({other: below(other) for other in others})
    return decision, {"mean_rmse": means, "runner_up": runner_up, "hsepsr_over_runner_up": ratio,
                      "runs_hsepsr_lowest": f"{wins}/{records.metric(CONDITION, 'rmse_mean').size}"}


@claim("moth_harder_than_slotcar",
       "The moth's policy is harder to learn than the slotcar's: the best learner's RMSE over the mean baseline's "
       "is higher here than on the slotcar (000 Figs 2D and 3E)",
       expected="the best learner's (lowest mean test RMSE) normalised RMSE over runs, moth's minus slotcar's: "
                "Welch's two-sided 95 % interval of the difference of means above 0 (level 5 %; independent "
                "experiments; the slotcar experiment's records in the same results folder)")
def harder_than_slotcar(records: Records):
    best = _best_learner(records)
    moth_nrmse = records.metric(CONDITION, f"nrmse_{best}")
    slotcar = records.sibling("slotcar")
    if slotcar is None:
        raise InsufficientData("no slotcar records in this results folder: run `lab run slotcar` there first")
    if slotcar.failed:  # as for the moth's own records: a claim needs every job
        raise InsufficientData(f"{len(slotcar.failed)} slotcar job(s) failed in this results folder")
    slot_best = min((n for n in LEARNERS if n != "mean"),
                    key=lambda n: float(np.mean(slotcar.metric(CONDITION, f"rmse_{n}"))))
    slot_nrmse = slotcar.metric(CONDITION, f"nrmse_{slot_best}")
    decision = compare_means(moth_nrmse, slot_nrmse, claim="greater")
    return decision, {"moth_best": best, "moth_best_nrmse": float(np.mean(moth_nrmse)), "slotcar_best": slot_best,
                      "slotcar_best_nrmse": float(np.mean(slot_nrmse)),
                      "slotcar_runs": slotcar.metric(CONDITION, "rmse_mean").size}


def aggregates(records: Records) -> dict:
    """Per learner: test RMSE and its ratio to the mean baseline; closed-loop time flown,
    collisions and path divergence (mean and CI over runs); the moth's own collision rate (pooled
    over every run's attempts, with a Wilson interval)."""
    out = {}
    for name in LEARNERS:
        collided = records.metric(CONDITION, f"closed_collided_{name}")  # 1 for a run whose flight collided
        out[name] = {key: mean_ci(records.metric(CONDITION, f"{key}_{name}")) for key in ("rmse", "nrmse", "closed_flown_s")}
        out[name]["closed_collided"] = proportion_ci(int(collided.sum()), collided.size)
        out[name]["closed_divergence_m"] = mean_ci(records.metric(CONDITION, f"closed_divergence_m_{name}"))
    attempts = records.metric(CONDITION, "attempts")  # each run's flights, TRIALS of them without a collision
    out["moth_collision_rate"] = proportion_ci(int(attempts.sum() - TRIALS * attempts.size), int(attempts.sum()))
    out["moth_reach_m"] = mean_ci(records.metric(CONDITION, "reach_m"))
    out["pca_explained_variance"] = mean_ci(records.metric(CONDITION, "pca_explained_variance"))
    out["error_by_phase"] = error_by_phase(records)
    return out


# The moth's saccades command +-2.8 rad/s and its smooth steering at most 1.0 rad/s before noise
# (HawkmothParameters): a recorded rotation beyond this is a saccade step.
SACCADE_ROTATION = 2.0
PHASES = ("saccade_edge", "saccade_middle", "steering")


def saccade_phases(rotation: np.ndarray) -> np.ndarray:
    """Per step of a recorded rotation: "saccade_edge" (a saccade's first or last step, or the
    step after it, where the command jumps), "saccade_middle" (the rest of a saccade) or
    "steering" (between saccades)."""
    inside = np.abs(np.asarray(rotation)) > SACCADE_ROTATION
    phases = np.where(inside, "saccade_middle", "steering").astype(object)
    change = np.flatnonzero(np.diff(inside.astype(int)) != 0) + 1  # first step of each new run
    for k in change:
        phases[k] = "saccade_edge"  # an onset, or the step after a saccade ends
        if not inside[k]:
            phases[k - 1] = "saccade_edge"  # a saccade's last step
    if inside[0]:
        phases[0] = "saccade_edge"
    return phases


def error_by_phase(records: Records) -> dict:
    """Where each learner's test error lies: per phase of the moth's rotation (``saccade_phases``),
    the share of the test trial's steps and of the learner's squared error, and the RMSE within
    the phase (mean and CI over runs)."""
    out: dict = {}
    rows = records.of(CONDITION)
    phases = [saccade_phases(np.asarray(r["arrays"]["test_rotation"])) for r in rows]
    out["share_of_steps"] = {ph: mean_ci([float(np.mean(p == ph)) for p in phases]) for ph in PHASES}
    for name in LEARNERS:
        block: dict = {}
        for ph in PHASES:
            shares, rmses = [], []
            for r, p in zip(rows, phases):
                error = (np.asarray(r["arrays"][f"predicted_{name}"]) - np.asarray(r["arrays"]["test_rotation"])) ** 2
                shares.append(float(error[p == ph].sum() / error.sum()))
                rmses.append(float(np.sqrt(error[p == ph].mean())) if np.any(p == ph) else float("nan"))
            block[ph] = {"share_of_squared_error": mean_ci(shares), "rmse": mean_ci(rmses)}
        out[name] = block
    return out


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_forest(ax, forest_seed: int, around: np.ndarray | None = None, margin: float = 3.0) -> None:
    """The forest's trunks to scale; the whole ring, or the square around the points ``around``."""
    from lab.domains.moth.forest import plant

    forest = plant(forest_seed)
    for (x, y), r in zip(forest.xy, forest.radius):
        ax.add_patch(_plt().Circle((x, y), r, color="0.25", lw=0))
    ax.set_aspect("equal")
    if around is None:
        lim = moth_constants.FOREST_OUTER_RADIUS + 1
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        return
    low, high = around.min(axis=0) - margin, around.max(axis=0) + margin
    centre, half = (low + high) / 2, (high - low).max() / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)


def figure_paths(records: Records, out_dir):
    """Fig. 3B: overhead paths of the three trials of run 0 over its forest (two train, red;
    the test, blue), and beside them the learned policies' closed-loop paths from the test start."""
    plt = _plt()
    record = records.of(CONDITION)[0]
    arrays = record["arrays"]
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 6.4))
    _draw_forest(left, int(record["seed"]))
    closed = np.concatenate([np.asarray(arrays[f"closed_path_{n}"]) for n in LEARNERS] + [np.asarray(arrays["path_2"])])
    _draw_forest(right, int(record["seed"]), around=closed)
    for i, colour in enumerate(("tab:red", "tab:red", "tab:blue")):
        path = np.asarray(arrays[f"path_{i}"])
        left.plot(path[:, 0], path[:, 1], color=colour, lw=1.4, label=("train" if i == 0 else None) if i < 2 else "test")
        left.plot(*path[0], "o", color="black", ms=4)
    left.legend(loc="upper right", fontsize=8)
    left.set_title(f"000 Fig. 3B: the moth's three trials in forest {record['seed']}", fontsize=10)
    test = np.asarray(arrays["path_2"])
    right.plot(test[:, 0], test[:, 1], color="tab:blue", lw=2.0, label="the moth (test trial)")
    for name, colour in zip(LEARNERS, ("gray", "tab:green", "tab:olive", "tab:orange", "tab:purple")):
        path = np.asarray(arrays[f"closed_path_{name}"])
        hit = record["metrics"][f"closed_collided_{name}"]
        right.plot(path[:, 0], path[:, 1], color=colour, lw=1.0, label=f"{name}{' (hit a trunk)' if hit else ''}")
        if hit:
            right.plot(*path[-1], "x", color=colour, ms=8, mew=2)
    right.legend(loc="upper right", fontsize=7)
    right.set_title("beyond 000: each learned policy flying from the test start", fontsize=10)
    return [save_figure(fig, out_dir / "fig3b_paths.png")]


def figure_views(records: Records, out_dir):
    """Fig. 3C: the moth's view at four instants of run 0's test trial beside where it was."""
    plt = _plt()
    record, flights = _first_run_flights(records)
    test = np.asarray(record["arrays"]["path_2"])
    frames = flights[2].images[EYE]
    instants = np.linspace(0, len(frames) - 1, 4).astype(int)
    fig = plt.figure(figsize=(13, 6))
    grid = fig.add_gridspec(4, 2, width_ratios=[1, 1.6])
    overhead = fig.add_subplot(grid[:, 0])
    _draw_forest(overhead, int(record["seed"]), around=test)
    overhead.plot(test[:, 0], test[:, 1], color="tab:blue", lw=1.2)
    dt = 1.0 / moth_constants.CONTROL_RATE_HZ
    headings = np.asarray(record["arrays"]["test_headings"])
    for row, k in enumerate(instants):
        overhead.annotate("", xy=test[k] + 1.5 * np.array([np.cos(headings[k]), np.sin(headings[k])]), xytext=test[k],
                          arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.5})
        overhead.annotate(f"{k * dt:.1f} s", test[k], xytext=(-14, -12), textcoords="offset points", fontsize=8,
                          color="tab:red")
        ax = fig.add_subplot(grid[row, 1])
        ax.imshow(frames[k], interpolation="nearest")
        ax.set_axis_off()
        ax.set_title(f"the moth's view at {k * dt:.1f} s ({moth_constants.EYE_FRAME[0]}x{moth_constants.EYE_FRAME[1]}, "
                     f"{2 * np.degrees(np.arctan(3 * np.tan(np.radians(moth_constants.EYE_FOVY / 2)))):.0f} degrees wide)",
                     fontsize=8)
    overhead.set_title("000 Fig. 3C: where the moth was (test trial, run 0)", fontsize=10)
    return [save_figure(fig, out_dir / "fig3c_views.png")]


def _check_as_recorded(record: dict, trial: int, states: np.ndarray) -> None:
    """Refuse a trial flown again whose path is not the one ``record`` holds (other code or versions)."""
    if not np.array_equal(np.round(states[:, :2], PATH_DECIMALS), np.asarray(record["arrays"][f"path_{trial}"])):
        raise RuntimeError(f"run {record['seed']}'s trial {trial} did not come out as recorded: recompute the records")


@functools.lru_cache(maxsize=2)
def _fly_again(forest: int, trial_seconds: float) -> list[Trajectory]:
    """A run's three trials flown again (the same code and seeds fly the same trials), frames
    included, for the outputs that need what the records do not keep."""
    env = moth_env(forest, trial_seconds)
    try:
        return fly_trials(env, forest)[0]
    finally:
        env.close()


def _first_run_flights(records: Records) -> tuple[dict, list[Trajectory]]:
    """Run 0's record and its trials flown again, each checked against its recorded path."""
    record = records.of(CONDITION)[0]
    flights = _fly_again(int(record["seed"]), float(EXPERIMENT.scales[record["scale"]].trial_seconds))
    for i, flight in enumerate(flights):
        _check_as_recorded(record, i, flight.states)
    return record, flights


def figure_prediction(records: Records, out_dir):
    """Fig. 3D: the best learner's expected rotation against the moth's on run 0's test trial."""
    plt = _plt()
    best = _best_learner(records)
    arrays = records.of(CONDITION)[0]["arrays"]
    truth, predicted = np.asarray(arrays["test_rotation"]), np.asarray(arrays[f"predicted_{best}"])
    t = np.arange(truth.size) / moth_constants.CONTROL_RATE_HZ
    fig, ax = plt.subplots(figsize=(10, 3.5))
    ax.plot(t, truth, color="tab:red", lw=1.0, label="the moth (true action)")
    ax.plot(t, predicted, color="tab:blue", lw=1.0, label=f"{best} (expected action)")
    ax.set_xlabel("time into the test trial (s)")
    ax.set_ylabel("rotation (rad/s)")
    ax.legend(fontsize=8)
    ax.set_title(f"000 Fig. 3D: the best learned policy ({best}) on the held-out trial, run 0")
    fig.tight_layout()
    return [save_figure(fig, out_dir / "fig3d_prediction.png")]


def figure_comparison(records: Records, out_dir):
    """Fig. 3E: test RMSE of each learner, mean and 95 % CI over runs; and its ratio to the mean baseline's."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    colours = ["gray", "tab:blue", "tab:blue", "tab:orange", "tab:orange"]
    for ax, key, label in ((axes[0], "rmse", "test RMSE of the expected rotation (rad/s)"),
                           (axes[1], "nrmse", "test RMSE / the mean baseline's")):
        stats = [mean_ci(records.metric(CONDITION, f"{key}_{n}")) for n in LEARNERS]
        means, err = ci_error_bars(stats)
        ax.bar(LEARNERS, means, yerr=np.nan_to_num(err), capsize=4, color=colours)
        ax.set_ylabel(label)
        if key == "nrmse":
            ax.axhline(1.0, color="black", lw=0.8, ls="--")
    fig.suptitle(f"000 Fig. 3E: reactive (blue) vs dynamic (orange), {stats[0]['n']} runs (forests)")
    return [save_figure(fig, out_dir / "fig3e_comparison.png")]


def figure_closed_loop(records: Records, out_dir):
    """Beyond the paper: time flown before a collision and path divergence per learned policy."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, label in ((axes[0], "closed_flown_s", "time flown before a collision (s, capped)"),
                           (axes[1], "closed_divergence_m", "mean distance from the moth's own path (m)")):
        means, err = ci_error_bars([mean_ci(records.metric(CONDITION, f"{key}_{n}")) for n in LEARNERS])
        ax.bar(LEARNERS, means, yerr=np.nan_to_num(err), capsize=4, color="tab:gray")
        ax.set_ylabel(label)
    fig.suptitle("Beyond 000: the learned policies flying the moth from the test start, seeing only its view")
    return [save_figure(fig, out_dir / "closed_loop.png")]


def figure_error_phases(records: Records, out_dir):
    """Where the test error lies: per learner, the share of its squared error in each phase of
    the moth's rotation (saccade edges, saccade middles, steering between saccades) beside the
    phases' share of the steps; and the RMSE within each phase (means over runs)."""
    plt = _plt()
    phases = error_by_phase(records)
    colours = {"saccade_edge": "tab:red", "saccade_middle": "tab:orange", "steering": "tab:blue"}
    labels = ["steps", *LEARNERS]
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4))
    bottom = np.zeros(len(labels))
    for ph in PHASES:
        shares = [phases["share_of_steps"][ph]["mean"]] + [phases[n][ph]["share_of_squared_error"]["mean"] for n in LEARNERS]
        left.bar(labels, shares, bottom=bottom, color=colours[ph], label=ph.replace("_", " "))
        bottom += shares
    left.set_ylabel("share of the test trial's steps / of squared error")
    left.legend(fontsize=8, loc="lower right")
    x = np.arange(len(LEARNERS))
    for i, ph in enumerate(PHASES):
        right.bar(x + (i - 1) * 0.27, [phases[n][ph]["rmse"]["mean"] for n in LEARNERS], width=0.27, color=colours[ph],
                  label=ph.replace("_", " "))
    right.set_xticks(x, LEARNERS)
    right.set_ylabel("test RMSE within the phase (rad/s)")
    right.legend(fontsize=8)
    fig.suptitle(f"Where the learners miss the moth: saccade edges are {100 * phases['share_of_steps']['saccade_edge']['mean']:.0f} % "
                 f"of the steps ({records.metric(CONDITION, 'rmse_mean').size} runs)")
    fig.tight_layout()
    return [save_figure(fig, out_dir / "error_by_phase.png")]


def video(records: Records, out_dir):
    """Run 0's test trial flown again: the overhead view and, beside it, the frame the moth
    acts on at that step (MP4, 20 frames per second: real time)."""
    import cv2

    from lab.sim import VideoWriter

    record = records.of(CONDITION)[0]
    scale = EXPERIMENT.scales[record["scale"]]
    seed = int(record["arrays"]["trial_seeds"][2])
    size = 480
    env = lab.make("lab/MothFlight-v0", forest_seed=int(record["seed"]), episode_seconds=float(scale.trial_seconds),
                   render_mode="rgb_array", render_width=size, render_height=size)
    overheads = []
    trial = rollout(env, hawkmoth(env, seed=seed), steps=env.unwrapped.config.max_episode_steps, seed=seed, on_frame=overheads.append)
    env.close()
    _check_as_recorded(record, 2, trial.states)
    path = out_dir / "videos" / "test_trial.mp4"
    eye_height = size * moth_constants.EYE_FRAME[1] // moth_constants.EYE_FRAME[0]
    blank = np.full(((size - eye_height) // 2, size, 3), 255, np.uint8)
    with VideoWriter(path, fps=moth_constants.CONTROL_RATE_HZ) as writer:
        # overheads[k] is the world after step k (k = 0: after reset); the moth saw images[k] there.
        for overhead, eye in zip(overheads, trial.images[EYE]):
            scaled = cv2.resize(eye, (size, eye_height), interpolation=cv2.INTER_NEAREST)
            side = np.vstack([blank, scaled, np.full((size - eye_height - blank.shape[0], size, 3), 255, np.uint8)])
            writer.write(np.concatenate([overhead, side], axis=1))
    return [path]


def dataset(records: Records, out_dir):
    """Run 0's three trials (the moth's frames, states and rotations) flown again, as a Minari
    dataset ``DATASET_ID`` under ``minari/``."""
    from lab.data import to_minari
    from lab.rollout import demonstrations_from

    record, flights = _first_run_flights(records)
    env = moth_env(int(record["seed"]), float(EXPERIMENT.scales[record["scale"]].trial_seconds))
    demos = demonstrations_from(env, flights, source="expert:hawkmoth")
    to_minari(demos, DATASET_ID, data_path=out_dir / "minari", overwrite=True)
    env.close()
    return [out_dir / "minari" / DATASET_ID]


def readme_paragraph(metrics: dict) -> str:
    """README's moth paragraph, every number read from ``metrics`` (metrics.json)."""
    claims = {c["id"]: c["measured"] for c in metrics["claims"]}
    verdicts = {c["id"]: c["verdict"] for c in metrics["claims"]}
    runs = metrics["runs"]["per_condition"][CONDITION]
    block = metrics["metrics"][CONDITION]
    harder, hsepsr = claims["moth_harder_than_slotcar"], claims["moth_hsepsr_best"]

    def nrmse(name: str, interval: bool = True) -> str:
        v = block[f"nrmse_{name}"]
        return f"{v['mean']:.3f}" + (f" [{v['ci_low']:.3f}, {v['ci_high']:.3f}]" if interval else "")

    label = {"n4sid": "N4SID", "hsepsr": "HSE-PSR"}  # the rest are named as they are
    learned = [n for n in LEARNERS if n != "mean"]
    ranked = sorted(learned, key=lambda n: block[f"nrmse_{n}"]["mean"])
    by_phase = metrics["metrics"]["error_by_phase"]
    edge_share = [by_phase[n]["saccade_edge"]["share_of_squared_error"]["mean"] for n in learned]
    edge_rmse = [by_phase[n]["saccade_edge"]["rmse"]["mean"] for n in LEARNERS]
    flights = {n: round(runs * (1.0 - block[f"closed_collided_{n}"]["mean"])) for n in LEARNERS}
    collided = metrics["metrics"]["moth_collision_rate"]
    order = ", ".join(f"{label.get(n, n)} {nrmse(n, n in (ranked[0], ranked[-1]))}" for n in ranked)
    flown = sorted(learned, key=lambda n: -flights[n])
    seconds = f"{metrics['scale']['trial_seconds']:g} s"
    harder_text = {"holds": "The moth's policy is harder to learn than the slotcar's",
                   "fails": "The moth's policy is not harder to learn than the slotcar's",
                   "undecided": "Whether the moth's policy is harder to learn than the slotcar's is undecided"
                   }[verdicts["moth_harder_than_slotcar"]]
    tally = claims_tally(metrics["claims"], owner="000's")
    return (
        f"**`{metrics['experiment']}`** ({metrics['figure']}): the modelled hawkmoth's rotation learned from image "
        f"features of its view by 000's {len(LEARNERS)} learners ({TRIALS - 1} trials of {seconds} train, one tests, "
        f"per forest); beyond the paper, every learned policy flies the moth from the test trial's start, seeing "
        f"only frames. Over {runs} forests {tally}. {harder_text} (the best "
        f"learner, {label.get(harder['moth_best'], harder['moth_best'])}, at {harder['moth_best_nrmse']:.3f} of the mean baseline's test RMSE "
        f"against the slotcar's {harder['slotcar_best_nrmse']:.3f}), but HSE-PSR is not the best learner: {order}; "
        f"HSE-PSR is lowest in {hsepsr['runs_hsepsr_lowest'].replace('/', ' of ')} runs. Where the error lies says why "
        f"(`error_by_phase.png`): the moth's saccade edges, "
        f"{by_phase['share_of_steps']['saccade_edge']['mean']:.0%} of the steps, where its command jumps at a time "
        f"set by a freshly drawn threshold or a Pareto timer, hold {min(edge_share):.0%}-{max(edge_share):.0%} of "
        f"each learner's squared error (RMSE {min(edge_rmse):.1f}-{max(edge_rmse):.1f} rad/s there for all five); "
        f"between saccades the previous rotation, which every learner sees, already predicts the smooth steering "
        f"(ridge {by_phase['ridge']['steering']['rmse']['mean']:.2f} rad/s), and HSE-PSR loses most inside "
        f"saccades ({by_phase['hsepsr']['saccade_middle']['rmse']['mean']:.2f} rad/s, against "
        f"{by_phase['ridge']['saccade_middle']['rmse']['mean']:.2f} for ridge). Flying the moth themselves from the "
        f"test start, " + ", ".join(f"{label.get(n, n)} completes {flights[n]} of {runs}" for n in flown) +
        f" flights of {seconds}, the mean baseline's constant turn {flights['mean']}; the modelled moth itself hit a "
        f"trunk in {collided['successes']} of its {collided['trials']} attempts ({collided['mean']:.1%} "
        f"[{collided['ci_low']:.1%}, {collided['ci_high']:.1%}], Wilson)."
    )


EXPERIMENT = Experiment(
    name="moth",
    figure="000 Fig. 3",
    description=(
        "A modelled hawkmoth (motion detectors, looming-triggered saccades, optic-flow balancing, motor noise) "
        "flies three 30 s trials from the centre of a ring-shaped forest of cylinders, seeing only its fogged "
        "96x32 view; mean, ridge and kernel regression (reactive) and N4SID and HSE-PSR (dynamic) learn its "
        "rotation from image features fitted on the first two trials and are scored on the third by the RMSE of "
        "the expected rotation, as in 000. Beyond the paper: every learned policy flies the moth in closed loop."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=2, params={"trial_seconds": 5.0}),
        "full": Scale("full", seeds=10, params={"trial_seconds": 30.0}),
    },
    run=run,
    figures=(figure_paths, figure_views, figure_prediction, figure_comparison, figure_closed_loop, figure_error_phases,
             video, dataset),
    claims=(hsepsr_best, harder_than_slotcar),
    aggregates=aggregates,
    golden_arrays=("test_rotation", *(f"predicted_{name}" for name in LEARNERS)),  # error_by_phase reads them
    summary=readme_paragraph,
    learner_params={},  # lab run moth --learner: a condition of its own, scored as the built-in one
    learner_table=learner_table,
    golden=GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic rendering, simulation and fits; only float "
                                                     "summation order may differ"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
