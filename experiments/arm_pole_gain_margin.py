"""Why a policy copied from the arm-held pole's demonstration does not balance (issue 18's
follow-up): how far a policy's gain can be off before it stops balancing, against how far off
the robot's vision channel is. A lab investigation, not a reproduction.

In ``arm-pole-dual`` no learner balances from the actions observed by vision (the fingertip's
acceleration from the blobs), while N4SID on the servo's commands does. Session 32's probes (runs
0-1 of arm-pole-dual, on an ideal servo) suggested why: the N4SID policy from the commands
balances 60 s; trained on the commands times 0.8 it lasted 5 s, times 0.5 under 2 s, and on the
commands smoothed by the vision channel's window about 2 s; the observed accelerations are 0.7-0.86
of the commands between 0.5 and 3 Hz. A copied policy has the person's stability margin and no
more, and the channel takes that margin away; 001's recipe designs its own Riccati controller on
a learned model instead. This experiment tests that on runs the probes never saw
(``SEED_OFFSET``).

Per run (``arm_pole_dual``'s person, pole and arm; one demonstration of ``demo_seconds`` on
the arm of the main experiment):

- the channel: the gain ``|H(f)|`` from the commands to the observed accelerations
  (``arm_pole_dual.vision_view``'s two channels of the same demonstration; Welch estimates,
  both axes averaged), and its mean over ``BAND_HZ``;
- per condition, a policy and its closed-loop balance time (``arm_pole_dual``'s trials and
  labeller) with every command multiplied by each gain of ``gains`` on its way to the arm, the
  policy unaware (it observes the command it issued):

  - ``n4sid_commanded``: N4SID on the commands (the copied policy that balances);
  - ``n4sid_observed``: N4SID on the observed accelerations (arm-pole-dual's ``n4sid``): is
    there a gain that rescues it?
  - ``recipe``: 001's recipe (``arm_pole``'s ``PredictiveLQR``) from the same demonstration.

A gain *window* of a run is the contiguous range of ``gains`` around 1 at which the policy
balanced every trial for the whole ``trial_seconds``; its lower edge ``lowest_gain`` (``nan`` if
gain 1 itself does not balance).
"""

from __future__ import annotations

import copy
import sys

import numpy as np
import scipy.signal

from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim, mean_ci
from lab.harness.plots import ci_error_bars, save_figure
from lab.harness.readme import claims_tally
from lab.harness.stats import compare_rate, median_ci
from lab.learners.policy_id.registry import make_policy_learner
from lab.policy import Policy
from lab_experiments._arm_pole import (BALANCED_SECONDS, make_env, recipe_from_demonstration, run_setup, seed_for,
                                       trial)
from lab_experiments._arm_pole_demonstrations import (CHANNELS, closed_loop, evaluation_seeds, person_labeller,
                                                      person_parameters, record_demonstration, vision_view)

SEED_OFFSET = 100  # runs 100+: apart from arm-pole-dual's runs 0-9, where the hypothesis was formed
BAND_HZ = (0.5, 3.0)  # where the person's corrections live (the channel's gain is flat there)
WELCH_SEGMENT = 256  # samples per Welch segment at 60 Hz: 0.23 Hz resolution
FREQUENCIES_HZ = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0)  # where the channel's gain is recorded
RUNS_BEYOND = 0.8  # "in most runs": the share of runs a comparison must hold in
_RATE_RULE = (f"the share of runs above {RUNS_BEYOND:g} ('in most runs'): its two-sided 95 % Clopper-Pearson "
              "interval wholly above (level 5 %; wholly below: fails)")


class GainError(Policy):
    """``policy`` with its every command multiplied by ``gain`` on the way to the arm; the policy
    observes what it believes it executed (the executed action divided by ``gain``)."""

    def __init__(self, policy: Policy, gain: float) -> None:
        self.policy, self.gain = policy, float(gain)

    def reset(self) -> None:
        self.policy.reset()

    def act(self, observation: np.ndarray) -> np.ndarray:
        return self.gain * np.asarray(self.policy.act(observation), dtype=np.float64)

    def observe(self, action: np.ndarray) -> None:
        self.policy.observe(np.asarray(action, dtype=np.float64) / self.gain)


def channel_gain(commanded: np.ndarray, observed: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz) and ``|H(f)|`` from ``commanded`` to ``observed`` actions (rows: time
    steps; the Welch cross-spectrum over the commands' spectrum, averaged over the action's
    axes)."""
    gains, segment = [], min(WELCH_SEGMENT, commanded.shape[0])
    for k in range(commanded.shape[1]):
        f, pxy = scipy.signal.csd(commanded[:, k], observed[:, k], fs=1.0 / dt, nperseg=segment)
        _, pxx = scipy.signal.welch(commanded[:, k], fs=1.0 / dt, nperseg=segment)
        gains.append(np.abs(pxy) / pxx)
    return f, np.mean(gains, axis=0)


def lowest_gain(gains, balanced) -> float:
    """The lower edge of the contiguous window of ``gains`` around 1 where ``balanced``; nan if
    gain 1 does not balance."""
    gains, balanced = np.asarray(gains, dtype=np.float64), np.asarray(balanced, dtype=bool)
    order = np.argsort(gains)
    gains, balanced = gains[order], balanced[order]
    one = int(np.flatnonzero(np.isclose(gains, 1.0))[0])
    if not balanced[one]:
        return float("nan")
    k = one
    while k > 0 and balanced[k - 1]:
        k -= 1
    return float(gains[k])


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    run_seed = seed + SEED_OFFSET
    setup = run_setup(run_seed)
    env = make_env(setup, float(scale.trial_seconds))
    dt, delay = env.unwrapped.dt, env.unwrapped.task.delay_frames
    parameters = person_parameters(env, setup)
    demo, attempts = record_demonstration(setup, float(scale.demo_seconds), seed_for(run_seed, 1),
                                                        parameters)
    views = {c: vision_view(demo, setup["pole_length"], dt, delay, c) for c in CHANNELS}
    f, h = channel_gain(views["commanded"].actions, views["observed"].actions, dt)
    band = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
    metrics = {"pole_length": setup["pole_length"], "demo_attempts": float(attempts),
               "channel_gain_in_band": float(np.mean(h[band]))}
    curves = {"channel_gain": [float(np.interp(x, f, h)) for x in FREQUENCIES_HZ], "balance_s": []}
    gains = [float(g) for g in scale.gains]
    trial_seeds = evaluation_seeds(run_seed, int(scale.eval_trials))
    if condition.kind == "recipe":
        learner = recipe_from_demonstration(env, run_seed, demo, setup["pole_length"])
        for g in gains:
            seconds = [trial(env, GainError(copy.deepcopy(learner), g), s, setup["pole_length"])[0]
                       for s in trial_seeds]
            curves["balance_s"].append(float(np.mean(seconds)))
    else:
        policy = make_policy_learner(condition.learner, run_seed).fit([views[condition.channel]])
        labeller = person_labeller(env, parameters, run_seed)
        for g in gains:
            balance, _ = closed_loop(env, GainError(policy, g), labeller, run_seed, scale)
            curves["balance_s"].append(balance)
    env.close()
    balanced = np.asarray(curves["balance_s"]) >= float(scale.trial_seconds) - 1e-9
    metrics["balance_s_at_1"] = curves["balance_s"][gains.index(1.0)]
    metrics["lowest_gain"] = lowest_gain(gains, balanced)
    metrics["balances_at_some_gain"] = float(balanced.any())
    return {"curves": curves, "metrics": metrics}


# ---------------------------------------------------------------------------------- claims


@claim("gain_recipe_wider_margin_than_copy",
       "001's recipe designs its own Riccati controller on a learned model, so it keeps balancing under gain errors "
       "that break a policy copied from the person's commands.",
       expected="runs in which the recipe's window reaches a lower gain than the N4SID policy copied from the "
                "commands (a copy that does not balance at gain 1 counts against the copy): " + _RATE_RULE)
def recipe_wider_margin(records: Records):
    copied, recipe = records.paired("n4sid_commanded", "recipe", "lowest_gain")  # NaN: gain 1 did not balance
    wider = np.where(np.isnan(copied), np.isfinite(recipe), recipe < copied)
    share = float(np.mean(wider))
    decision = compare_rate(int(np.sum(wider)), int(wider.size), RUNS_BEYOND, claim="greater")
    return decision, {"share_of_runs": share, "runs": int(wider.size),
                      "median_lowest_gain_copy": float(np.nanmedian(copied)) if np.isfinite(copied).any() else None,
                      "median_lowest_gain_recipe": float(np.nanmedian(recipe)) if np.isfinite(recipe).any() else None}


@claim("gain_channel_below_copy_window",
       "The vision channel scales the person's corrections by less than a copied policy tolerates, so a policy "
       "learned from the observed accelerations inherits a gain outside its window.",
       expected=f"runs in which the channel's mean gain over {BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz is below the lowest "
                "gain at which the N4SID policy copied from the commands still balances (a copy that does not balance "
                "at gain 1 counts against the claim): " + _RATE_RULE)
def channel_below_window(records: Records):
    channel = records.metric("n4sid_commanded", "channel_gain_in_band")
    lowest = records.metric("n4sid_commanded", "lowest_gain")
    below = np.isfinite(lowest) & (channel < lowest)
    share = float(np.mean(below))
    decision = compare_rate(int(np.sum(below)), int(below.size), RUNS_BEYOND, claim="greater")
    return decision, {"share_of_runs": share, "runs": int(channel.size),
                      "channel_gain_in_band": mean_ci(channel),
                      "copy_lowest_gain_median": float(np.nanmedian(lowest)) if np.isfinite(lowest).any() else None,
                      "copy_balances_at_gain_1": int(np.isfinite(lowest).sum())}


@claim("gain_does_not_rescue_the_observed_policy",
       "The channel is not a gain alone (it also smooths away the corrections above ~4 Hz), so no gain makes the "
       "policy learned from the observed accelerations balance.",
       expected="runs in which the N4SID policy learned from the observed accelerations balances at no gain of the "
                "grid: " + _RATE_RULE)
def gain_does_not_rescue(records: Records):
    rescued = records.metric("n4sid_observed", "balances_at_some_gain")
    share = float(np.mean(rescued == 0))
    decision = compare_rate(int(np.sum(rescued == 0)), int(rescued.size), RUNS_BEYOND, claim="greater")
    best = records.curve("n4sid_observed", "balance_s").max(axis=1)
    # The best balance time is bounded below by 0 and most runs sit near it: its median with the
    # order-statistic interval (a t interval crossed 0: [-1.3, 34.1]).
    return decision, {"share_of_runs_never_balanced": share, "runs": int(rescued.size),
                      "best_balance_s": median_ci(best)}


def aggregates(records: Records) -> dict:
    """Per condition: balance time per gain (mean, CI), the lowest balancing gain (median,
    order-statistic CI; nan runs counted as not reached); the channel's gain per frequency."""
    scale = records.of(records.conditions[0])[0]["scale"]
    out: dict = {"gains": [float(g) for g in EXPERIMENT.scales[scale].params["gains"]], "by_condition": {}}
    for condition in records.conditions:
        curve = records.curve(condition, "balance_s")
        lowest = records.metric(condition, "lowest_gain")
        out["by_condition"][condition] = {
            "balance_s_by_gain": [mean_ci(curve[:, j]) for j in range(curve.shape[1])],
            "lowest_gain": median_ci(np.where(np.isnan(lowest), np.inf, lowest)),
        }
    first = records.conditions[0]
    out["channel_gain_by_frequency"] = {f"{f:g}_hz": median_ci(records.curve(first, "channel_gain")[:, j])
                                        for j, f in enumerate(FREQUENCIES_HZ)}
    out["channel_gain_in_band"] = mean_ci(records.metric(first, "channel_gain_in_band"))
    return out


# --------------------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_gain_window(records: Records, out_dir):
    """Balance time against the gain error per policy (mean and 95 % CI over runs), the channel's
    in-band gain beside (median and range over runs); and the channel's gain per frequency."""
    plt = _plt()
    scale = records.of(records.conditions[0])[0]["scale"]
    gains = np.array(EXPERIMENT.scales[scale].params["gains"], dtype=np.float64)
    fig, (ax, ax_channel) = plt.subplots(1, 2, figsize=(12.0, 4.4), dpi=120)
    styles = {"n4sid_commanded": ("tab:red", "N4SID on the commands"),
              "n4sid_observed": ("tab:pink", "N4SID on the observed accelerations"),
              "recipe": ("tab:green", "001's recipe")}
    for condition in records.conditions:
        colour, label = styles[condition]
        means, err = ci_error_bars([mean_ci(column) for column in records.curve(condition, "balance_s").T])
        ax.errorbar(gains, means, yerr=err, color=colour, marker="o", capsize=3, label=label)
    channel = records.metric(records.conditions[0], "channel_gain_in_band")
    ax.axvspan(channel.min(), channel.max(), color="tab:blue", alpha=0.15,
               label=f"vision channel's gain, {BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz (range over runs)")
    ax.axvline(np.median(channel), color="tab:blue", lw=1)
    ax.set(xscale="log", xlabel="gain on every command (1: as the policy meant it)", ylabel="balance time per trial (s)",
           title="How far off a policy's gain may be")
    ax.set_xticks(gains, [f"{g:g}" for g in gains])
    ax.minorticks_off()
    curve = records.curve(records.conditions[0], "channel_gain")
    stats = [median_ci(curve[:, j]) for j in range(curve.shape[1])]
    ax_channel.plot(FREQUENCIES_HZ, [s["median"] for s in stats], color="tab:blue", marker="o")
    ax_channel.fill_between(FREQUENCIES_HZ, [s["median_ci_low"] for s in stats], [s["median_ci_high"] for s in stats],
                            color="tab:blue", alpha=0.15)
    ax_channel.axvspan(*BAND_HZ, color="gray", alpha=0.1)
    ax_channel.set(xlabel="frequency (Hz)", ylabel="|H|: observed acceleration / command",
                   title="The vision channel (median over runs, 95 % CI)", ylim=(0, 1.1))
    for a in (ax, ax_channel):
        a.grid(alpha=0.3)
    ax.set_ylim(top=1.45 * float(EXPERIMENT.scales[scale].params["trial_seconds"]))  # room for the legend
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    fig.tight_layout()
    return [save_figure(fig, out_dir / "gain_window.png")]


def _gain_range(gains: list[float]) -> str:
    return f"{min(gains):g}-{max(gains):g}" if min(gains) != max(gains) else f"{gains[0]:g}"


def readme_paragraph(metrics: dict) -> str:
    """README's arm-pole-gain-margin paragraph, every number read from ``metrics`` (metrics.json)."""
    claims = {c["id"]: c for c in metrics["claims"]}
    tally = claims_tally(metrics["claims"], owner="its", noun="claims")
    scale, block = metrics["scale"], metrics["metrics"]
    runs = metrics["runs"]["per_condition"]["n4sid_commanded"]
    trial = scale["trial_seconds"]
    gains = block["gains"]

    def balancing(condition: str) -> tuple[list[float], list[float]]:
        """The gains at which every run balanced every trial (the mean over runs is the whole trial), and
        those at which some run may have (one run balancing every trial lifts the mean to trial / runs)."""
        means = [s["mean"] for s in block["by_condition"][condition]["balance_s_by_gain"]]
        every = [g for g, m in zip(gains, means) if m >= trial - 1e-9]
        some = [g for g, m in zip(gains, means) if m * runs >= trial - 1e-9]
        return every, some

    copy_every, copy_some = balancing("n4sid_commanded")
    _, observed_some = balancing("n4sid_observed")
    channel = claims["gain_channel_below_copy_window"]
    rescue = claims["gain_does_not_rescue_the_observed_policy"]
    recipe = claims["gain_recipe_wider_margin_than_copy"]
    band = channel["measured"]["channel_gain_in_band"]
    above = [f for f in FREQUENCIES_HZ if f > BAND_HZ[1]][:2]
    by_frequency = block["channel_gain_by_frequency"]
    below = round(channel["measured"]["share_of_runs"] * channel["measured"]["runs"])
    never = round(rescue["measured"]["share_of_runs_never_balanced"] * rescue["measured"]["runs"])
    other = rescue["measured"]["runs"] - never
    rescued = (f"; in the other {other} it balances only at gains of {_gain_range(observed_some)}, which undoes the "
               f"channel's gain" if other and observed_some else "")
    recipe_runs = block["recipe"]["lowest_gain"]["finite"]
    lower = round(recipe["measured"]["share_of_runs"] * recipe["measured"]["runs"])
    copy_low = channel["measured"]["copy_lowest_gain_median"]
    hypothesis = {"holds": "supported", "fails": "not supported",
                  "undecided": "neither supported nor contradicted"}[recipe["verdict"]]
    return (
        f"**`arm-pole-gain-margin`** (a lab investigation, issue 18's follow-up): why a policy copied from the "
        f"arm-held pole's demonstration does not balance, on runs {SEED_OFFSET}-{SEED_OFFSET + runs - 1} (apart from "
        f"arm-pole-dual's); {tally}. Every "
        f"command is multiplied by a gain error on its way to the arm. The N4SID policy copied from the commands "
        f"balances the full {trial:g} s only in a narrow window of gains: in every run at "
        f"{_gain_range(copy_every)}, in no run below {min(copy_some):g} or above {max(copy_some):g}, the window's "
        f"lower edge {copy_low:g} in the median run. The vision channel's gain from command to observed acceleration "
        f"is {band['mean']:.2f} [{band['ci_low']:.2f}, {band['ci_high']:.2f}] over {BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz, "
        f"and (medians over runs) "
        + ", ".join(f"{by_frequency[f'{f:g}_hz']['median']:.2f} at {f:g} Hz" for f in above)
        + f". It lies below the copy's window in {below} of {channel['measured']['runs']} runs. The same N4SID "
        f"learned from the observed accelerations balances at no gain in {never} of {rescue['measured']['runs']} "
        f"runs{rescued}. Our hypothesis that 001's recipe tolerates wider gain errors is "
        f"{hypothesis}: its lowest balancing gain is "
        f"{recipe['measured']['median_lowest_gain_recipe']:g} (median of the {recipe_runs} runs it balances at gain 1 "
        f"in), against the copy's {recipe['measured']['median_lowest_gain_copy']:g}, and it is lower in "
        f"{'only ' if recipe['verdict'] == 'fails' else ''}{lower} of {recipe['measured']['runs']} runs."
    )


GAINS = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0]

EXPERIMENT = Experiment(
    name="arm-pole-gain-margin",
    figure="beyond 000 and 001",
    description=(
        "Why a policy copied from the arm-held pole's demonstration does not balance: the gain error a copied policy "
        "(N4SID on the commands) and 001's recipe tolerate, against the gain of the robot's vision channel, on runs "
        "apart from arm-pole-dual's."
    ),
    conditions=(
        Condition("n4sid_commanded", {"kind": "policy", "learner": "n4sid", "channel": "commanded"}),
        Condition("n4sid_observed", {"kind": "policy", "learner": "n4sid", "channel": "observed"}),
        Condition("recipe", {"kind": "recipe"}),
    ),
    scales={
        "quick": Scale("quick", seeds=1, params={"demo_seconds": 3.0, "trial_seconds": 2.0, "eval_trials": 1,
                                                 "gains": [0.8, 1.0]}),
        "full": Scale("full", seeds=10, params={"demo_seconds": 30.0, "trial_seconds": BALANCED_SECONDS,
                                                "eval_trials": 2, "gains": GAINS}),
    },
    run=run,
    figures=(figure_gain_window,),
    claims=(recipe_wider_margin, channel_below_window, gain_does_not_rescue),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=GoldenTolerance(atol=0.0, rtol=1e-9, why="deterministic simulation, vision noise, people and learners; only "
                                                     "float summation order may differ"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
