"""Where Q-learning for the cart-pole LQR is one-shot, by kind and level of noise (issue 19,
item 7; 001 §2.2, Fig. 4): a lab investigation.

001 learns the cart-pole's LQR gain by Q-learning in one trial on a "noisy simulation" it does
not specify. In ``cartpole-lqr`` Bradtke's RLS Q-learning fails under our 0.2 N process noise
and holds without it. The errors-in-variables reading: RLS regresses the cost on
``psi(z) - psi(z')`` and the regressor carries the noise of ``x'``, so its estimate is biased
by any noise the learner does not measure; LSTD-Q uses ``psi(z)`` as an instrument, which is
uncorrelated with noise entering after ``z`` (process noise), so it is not, but it shares noise
in the measurement of ``x`` itself (sensor noise), so there it is biased too. The same force
error, measured (the executed force recorded), is only more exploration and biases neither.

Each condition is ``cartpole-lqr``'s Q-learning from K_demo (the same job function, the same
30 s noisy demonstration) with one kind of noise in the trial, at one level, the others off:

- ``exploration``: no noise; exploration 0.5-4 N (001's exploration is not given; ours is 2 N);
- ``process``: the unmeasured random force on the cart, 0.02-0.4 N (cartpole-lqr: 0.2 N);
- ``actuator``: an execution error of 0.02-0.4 N that the learner measures (it learns from the
  executed force). On this cart-pole the unmeasured version is the process noise itself: the
  motor's force and the disturbance act on the same joint;
- ``sensor``: encoder noise on every state sensor, 0.01-3x cartpole-noise's nominal levels
  (5 mm, 2 cm/s, 5 mrad, 20 mrad/s; the expert balances up to 4x there). A quick run of 1x-8x
  found both estimators' first improvement lost (error ~0.99) already at 1x, and the full run of
  0.1x-3x no run one-shot at any level, so the range reaches down to 0.01x.

The bias is tested directly by ``first_improvement_error``: the gain of the first policy
evaluation against the exact improvement of K0 on the linearisation, before feedback compounds
it. One-shot is ``cartpole-lqr``'s criterion (no failure, within 5 % of the optimal gain and
still there at the end of the 150 s trial).
"""

from __future__ import annotations

import sys

import numpy as np

from lab.harness import Condition, Experiment, Records, Scale, claim
from lab.harness.readme import and_list, claims_tally
from lab.harness.stats import compare_median_to, compare_medians, median_ci
from lab.harness.plots import save_figure
from lab_experiments._cartpole import LEARNING_TRIAL_GOLDEN, learning_trial, one_shot_runs

ESTIMATORS = ("rls", "lstd")
LEVELS = {  # kind: (levels, the condition parameters of one level)
    "exploration": ((0.5, 1.0, 2.0, 4.0), lambda v: {"exploration_std": v, "process_noise": 0.0}),
    "process": ((0.02, 0.05, 0.1, 0.2, 0.4), lambda v: {"process_noise": v}),
    "actuator": ((0.02, 0.05, 0.1, 0.2, 0.4), lambda v: {"actuator_noise": v, "process_noise": 0.0}),
    "sensor": ((0.01, 0.03, 0.1, 0.3, 1.0, 3.0), lambda v: {"sensor_noise_scale": v, "process_noise": 0.0}),
}
UNITS = {"exploration": "N", "process": "N", "actuator": "N", "sensor": "x nominal"}
REFERENCE = "exploration", 2.0  # the noise-free reference: cartpole-lqr's exploration, no noise


def condition_name(estimator: str, kind: str, level: float) -> str:
    return f"{estimator}_{kind}_{level:g}"


CONDITIONS = tuple(
    Condition(condition_name(estimator, kind, level),
              {"learner": "q", "estimator": estimator, "start": "demo", "kind": kind, "level": level, **params(level)})
    for estimator in ESTIMATORS for kind, (levels, params) in LEVELS.items() for level in levels
)


def _first_error(records: Records, estimator: str, kind: str, level: float) -> np.ndarray:
    return records.metric(condition_name(estimator, kind, level), "first_improvement_error")


def _paired_gap(records: Records, a: tuple[str, str, float], b: tuple[str, str, float]) -> np.ndarray:
    """Run by run (matched by seed: a seed's conditions share its system draw and trial seeds),
    the first-improvement error of condition ``a`` minus that of ``b``."""
    return np.subtract(*records.paired(condition_name(*a), condition_name(*b), "first_improvement_error"))


def _one_shot_fraction(records: Records, condition: str) -> float:
    return float(np.mean(one_shot_runs(records, condition)))


_MEDIANS_TEST = ("two-sided 95 % interval of the difference of medians above 0 (each median's 97.5 % "
                 "order-statistic interval, Bonferroni; level 5 %)")
_PAIRED_TEST = "its two-sided 95 % order-statistic interval above 0 (level 5 %)"


@claim("q_rls_biased_by_unmeasured_noise",
       "RLS Q-learning's policy evaluation is biased by noise it does not measure (errors in variables), so its "
       "failure under process noise is the estimator's",
       expected="median(RLS's first-improvement error at the highest process-noise level) - median(at its noise-free "
                f"reference, exploration 2 N without noise): {_MEDIANS_TEST}")
def rls_biased(records: Records):
    reference = _first_error(records, "rls", *REFERENCE)
    high = _first_error(records, "rls", "process", LEVELS["process"][0][-1])
    return (compare_medians(high, reference, claim="greater"),
            {"reference": median_ci(reference), "process": median_ci(high)})


@claim("q_measured_noise_does_not_bias_rls",
       "The same force error, measured, does not bias RLS: the bias comes from what the learner does not see",
       expected="the median of the paired per-run differences of RLS's first-improvement error at the highest level, "
                f"process noise (unmeasured) minus actuator noise (measured): {_PAIRED_TEST}")
def measured_noise_unbiased(records: Records):
    level = LEVELS["process"][0][-1]
    gap = _paired_gap(records, ("rls", "process", level), ("rls", "actuator", level))
    return compare_median_to(gap, 0.0, claim="greater"), {"process_minus_actuator": median_ci(gap)}


@claim("q_lstd_unbiased_where_rls_is_not",
       "LSTD-Q's instrument removes that bias: under process noise its first improvement is closer to the exact "
       "one than RLS's",
       expected="the median of the paired per-run differences RLS - LSTD-Q of the first-improvement error at the "
                f"highest process-noise level: {_PAIRED_TEST}")
def lstd_unbiased(records: Records):
    level = LEVELS["process"][0][-1]
    gap = _paired_gap(records, ("rls", "process", level), ("lstd", "process", level))
    return compare_median_to(gap, 0.0, claim="greater"), {"rls_minus_lstd": median_ci(gap)}


@claim("q_sensor_noise_biases_lstd_too",
       "Sensor noise enters the instrument as well as the regressor, so LSTD-Q is biased by it too",
       expected="median(LSTD-Q's first-improvement error at the highest sensor level) - median(at its noise-free "
                f"reference): {_MEDIANS_TEST}")
def sensor_biases_lstd(records: Records):
    reference = _first_error(records, "lstd", *REFERENCE)
    high = _first_error(records, "lstd", "sensor", LEVELS["sensor"][0][-1])
    return (compare_medians(high, reference, claim="greater"),
            {"reference": median_ci(reference), "sensor": median_ci(high)})


def aggregates(records: Records) -> dict:
    """The map: per estimator, kind and level, the fraction of runs one-shot and the median
    first-improvement and final gain errors."""
    table: dict = {}
    for estimator in ESTIMATORS:
        for kind, (levels, _) in LEVELS.items():
            for level in levels:
                name = condition_name(estimator, kind, level)
                table.setdefault(estimator, {}).setdefault(kind, {})[f"{level:g}"] = {
                    "one_shot_fraction": _one_shot_fraction(records, name),
                    "dropped_fraction": float(np.mean(records.metric(name, "dropped"))),
                    "first_improvement_error": median_ci(records.metric(name, "first_improvement_error")),
                    "final_gain_error_median": float(np.median(records.metric(name, "final_gain_error")))}
    return {"map": table}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_map(records: Records, out_dir):
    """The fraction of runs one-shot per kind (rows) and level (columns), one panel per estimator."""
    plt = _plt()
    kinds = list(LEVELS)
    fig, axes = plt.subplots(1, len(ESTIMATORS), figsize=(10.0, 3.8), dpi=120, sharey=True)
    for ax, estimator in zip(axes, ESTIMATORS):
        width = max(len(levels) for levels, _ in LEVELS.values())
        grid = np.full((len(kinds), width), np.nan)
        for i, k in enumerate(kinds):
            for j, v in enumerate(LEVELS[k][0]):
                grid[i, j] = _one_shot_fraction(records, condition_name(estimator, k, v))
        ax.imshow(np.ma.masked_invalid(grid), vmin=0, vmax=1, cmap="viridis", aspect="auto")
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                ax.text(j, i, f"{value:.1f}", ha="center", va="center", color="w" if value < 0.6 else "k")
        ax.set_xticks(range(width), [f"level {j + 1}" for j in range(width)])
        ax.set_yticks(range(len(kinds)),
                      [f"{k} ({', '.join(f'{v:g}' for v in LEVELS[k][0])} {UNITS[k]})" for k in kinds])
        ax.set_title({"rls": "Bradtke's RLS Q-learning", "lstd": "LSTD-Q"}[estimator])
    fig.suptitle("Cart-pole Q-learning from K_demo: fraction of runs one-shot (learned in one trial)")
    fig.tight_layout()
    return [save_figure(fig, out_dir / "one_shot_map.png")]


def figure_bias(records: Records, out_dir):
    """Median first-improvement error (95 % CI) against the level of each kind of noise."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(LEVELS), figsize=(13.0, 3.6), dpi=120, sharey=True)
    for ax, (kind, (levels, _)) in zip(axes, LEVELS.items()):
        for estimator, colour in zip(ESTIMATORS, ("tab:red", "tab:blue")):
            stats = [median_ci(_first_error(records, estimator, kind, v)) for v in levels]
            mid = np.array([s["median"] for s in stats])
            err = np.array([[s["median"] - s["median_ci_low"] for s in stats],
                            [s["median_ci_high"] - s["median"] for s in stats]])
            ax.errorbar(levels, mid, yerr=np.clip(err, 0, None), color=colour, marker="o", capsize=3, label=estimator)
        ax.set(xscale="log", yscale="log", title=kind, xlabel=f"level ({UNITS[kind]})")
        ax.set_xticks(levels, [f"{v:g}" for v in levels])
        ax.minorticks_off()
    axes[0].set_ylabel("first improvement: ||K1 - K1_exact|| / ||K1_exact||")
    axes[0].legend()
    fig.suptitle("The first policy evaluation's bias by kind and level of noise (median over runs, 95 % CI)")
    fig.tight_layout()
    return [save_figure(fig, out_dir / "first_improvement_error.png")]


def _level(kind: str, level: float) -> str:
    return f"{level:g}x" if UNITS[kind].startswith("x") else f"{level:g} {UNITS[kind]}"


def _levels(kind: str, levels: list[float]) -> str:
    """``levels`` with the unit once, at the end: "0.1 and 0.2 N"."""
    return and_list([f"{v:g}" for v in levels[:-1]] + [_level(kind, levels[-1])])


def _where_one_shot(counts: dict[float, int], kind: str, runs: int, unit_note: str = "") -> str:
    """Where one estimator is one-shot over one kind's levels (lowest first), in the README's
    words: the levels one-shot in most of the ``runs``, then those one-shot in a few."""
    levels = list(counts)
    most = [v for v in levels if 2 * counts[v] > runs]
    few = [v for v in levels if 0 < counts[v] and 2 * counts[v] <= runs]
    if not most and not few:
        return f"at no level down to {_level(kind, levels[0])}{unit_note}"
    by_count: dict[int, list[float]] = {}
    for v in few:
        by_count.setdefault(counts[v], []).append(v)
    minor = "; ".join(f"{n} of {runs} at {_levels(kind, vs)}" for n, vs in by_count.items())
    if not most:
        return f"only in {minor}"
    if len(most) == 1:
        text = f"only at {_level(kind, most[0])}"
    elif most == levels[:len(most)]:
        text = f"up to {_level(kind, most[-1])}"
    else:
        text = f"at {_levels(kind, most)}"
    return f"{text} ({and_list([str(counts[v]) for v in most])} of {runs}" + (f"; {minor})" if minor else ")")


def readme_paragraph(metrics: dict) -> str:
    """README's paragraph on where Q-learning is one-shot, every number read from ``metrics``."""
    table = metrics["metrics"]["map"]
    runs = metrics["runs"]["per_condition"]
    measured = {c["id"]: c["measured"] for c in metrics["claims"]}
    label = {"rls": "RLS", "lstd": "LSTD-Q"}

    def counts(estimator: str, kind: str) -> dict[float, int]:
        return {v: round(table[estimator][kind][f"{v:g}"]["one_shot_fraction"]
                         * runs[condition_name(estimator, kind, v)]) for v in LEVELS[kind][0]}

    def n_runs(estimator: str, kind: str) -> int:
        return runs[condition_name(estimator, kind, LEVELS[kind][0][0])]

    def every_run(kind: str) -> bool:
        return all(counts(e, kind)[v] == runs[condition_name(e, kind, v)] for e in ESTIMATORS for v in LEVELS[kind][0])

    def where(kind: str, first: str = "", unit_note: str = "") -> str:
        """Each estimator's levels one-shot; ``first`` after the first estimator's name only."""
        return ", ".join(f"{label[e]} {first if k == 0 else ''}"
                         f"{_where_one_shot(counts(e, kind), kind, n_runs(e, kind), unit_note)}"
                         for k, e in enumerate(ESTIMATORS))

    explore, actuator, process = (LEVELS[k][0] for k in ("exploration", "actuator", "process"))
    explore_range = f"{explore[0]:g}-{_level('exploration', explore[-1])}"
    if every_run("exploration") and every_run("actuator"):
        n = max(runs.values())
        clean = (f"Bradtke's RLS and LSTD-Q are one-shot in {n} of {n} runs with exploration only ({explore_range}) "
                 f"and with a measured actuator error (up to {_level('actuator', actuator[-1])})")
    else:
        clean = (f"With exploration only ({explore_range}) Bradtke's {where('exploration', 'is one-shot ')}; with a "
                 f"measured actuator error (up to {_level('actuator', actuator[-1])}) {where('actuator')}")

    def bias(estimator: str, level: float) -> float:
        return table[estimator]["process"][f"{level:g}"]["first_improvement_error"]["median"]

    def slope(estimator: str) -> float:  # on log-log axes, between the two lowest levels
        rise = bias(estimator, process[1]) / bias(estimator, process[0])
        return float(np.log(rise) / np.log(process[1] / process[0]))

    sensor = measured["q_sensor_noise_biases_lstd_too"]
    verdicts = {c["id"]: c["verdict"] for c in metrics["claims"]}
    unmeasured = ("errors in variables; " if verdicts["q_rls_biased_by_unmeasured_noise"] == "holds"
                  and verdicts["q_measured_noise_does_not_bias_rls"] == "holds" else "")
    sensor_bias = {"holds": "biases LSTD-Q too", "fails": "does not bias LSTD-Q",
                   "undecided": "is not shown to bias LSTD-Q, its claim undecided",
                   }[verdicts["q_sensor_noise_biases_lstd_too"]]
    total = len(metrics["claims"])
    verdict = (f"all {total} of its claims on the bias hold" if all(v == "holds" for v in verdicts.values())
               else claims_tally(metrics["claims"], owner="its", noun="claims on the bias"))
    return (
        f"**`cartpole-q-noise`** (a lab investigation, issue 19): where 001 Fig. 4's Q-learning is one-shot, by kind "
        f"and level of noise in the trial; {verdict}. {clean}; under the unmeasured process force "
        f"{where('process', 'is one-shot ')}; under sensor noise {where('sensor', '', ' the nominal encoder noise')}. "
        f"The first policy evaluation's error against the exact improvement grows with the process noise for RLS "
        f"from {bias('rls', process[0]):.2f} at {_level('process', process[0])} to {bias('rls', process[-1]):.2f} at "
        f"{_level('process', process[-1])} ({unmeasured}log-log slope {slope('rls'):.1f} between the two "
        f"lowest levels), for LSTD-Q from {bias('lstd', process[0]):.3f} to {bias('lstd', process[-1]):.2f} (slope "
        f"{slope('lstd'):.1f} there); sensor noise {sensor_bias} ({sensor['sensor']['median']:.2f} at "
        f"{_level('sensor', LEVELS['sensor'][0][-1])}, against {sensor['reference']['median']:.3f} without noise)."
    )


EXPERIMENT = Experiment(
    name="cartpole-q-noise",
    figure="lab investigation (issue 19; 001 Fig. 4's 'noisy simulation')",
    description=(
        "cartpole-lqr's Q-learning from K_demo (Bradtke's RLS and LSTD-Q) with one kind of noise in the trial at a "
        "time (exploration only, unmeasured process force, measured actuator error, sensor noise), each over four "
        "levels: where each estimator is one-shot, and the first policy evaluation's bias."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=1, params={"trial_seconds": 12.0}),  # one evaluation phase: the first improvement
        "full": Scale("full", seeds=10, params={"trial_seconds": 150.0}),
    },
    run=learning_trial,
    figures=(figure_map, figure_bias),
    claims=(rls_biased, measured_noise_unbiased, lstd_unbiased, sensor_biases_lstd),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=LEARNING_TRIAL_GOLDEN,
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
