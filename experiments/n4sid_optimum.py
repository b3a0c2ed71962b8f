"""The lab's N4SID policy learner against the optimal predictor (issue 19, item 6): a lab
investigation, not a reproduction.

000 identifies dynamic policies by subspace identification; how close an estimate comes to the
best possible policy model can be measured only where the generating policy is known. Each run
draws one known linear policy (``lab.learners.policy_id.known_systems``) and 2500 training and
5000 test samples from it, fits every estimator on the same data, and scores each by its
held-out one-step RMSE over the optimum's, the innovation's standard deviation (the first
``BURN_IN`` test steps, the predictors' start-up from ``z = 0``, left out for all):

- ``lab``: ``N4SIDPolicy()``, the lab's default (PBSID, order by the singular-value criterion,
  prediction-error refinement on the errors after each sequence's first ``horizon`` steps);
- ``subspace``: its subspace estimate alone (same order, no refinement);
- ``refined_from_z0``: that estimate refined on every error, the predictor's start-up from
  ``z = 0`` included (the lab's default before this issue);
- ``n4sid``: the lab's N4SID (open-loop) subspace estimate, same order, no refinement;
- ``nfoursid``: the ``nfoursid`` package (a peer N4SID, test extra) at the same order and
  horizon on the centred data, run as the steady-state Kalman predictor of its identified noise
  covariances;
- ``true``: the generating policy's own predictor: the optimum's realised value on the test
  data (about 1, by ±1/sqrt(2 x 5000) sampling).

Conditions (ours): ``open_loop`` (observations 30x the innovation's scale), ``open_loop_strong``
(200x: a policy whose actions are almost all predictable), ``closed_loop`` (an LQG controller
on a random plant, action noise exciting the loop: the LfD case, where open-loop N4SID is
biased).
"""

from __future__ import annotations

import sys
import warnings

import numpy as np

from lab.data import Trajectory
from lab.harness import Condition, Experiment, GoldenTolerance, Records, Scale, claim, mean_ci
from lab.harness.plots import save_figure
from lab.harness.readme import claims_tally
from lab.harness.stats import all_of, compare_median_to, median_ci
from lab.learners.policy_id.known_systems import (closed_loop, lqg_controller, random_innovation_policy,
                                                  random_plant, simulate_policy, slow_observations)
from lab.learners.policy_id.n4sid import N4SIDPolicy
from lab.learners.policy_id.policies import Standardizer
from lab.learners.policy_id.subspace import (IdentificationWarning, kalman_predictor_gain, n4sid, pbsid,
                                             prediction_errors, refine_prediction_error)

BURN_IN = 50
HORIZON = 10  # N4SIDPolicy's default, and nfoursid's block rows
NOISE = 0.1  # the innovation's (action noise's) standard deviation: the optimum
ESTIMATORS = ("lab", "subspace", "refined_from_z0", "n4sid", "nfoursid", "true")
NEAR_OPTIMUM = 1.03  # median RMSE over the optimum's; 23-30 parameters on 2500 samples cost ~0.5 %
NOT_WORSE_MARGIN = 0.01  # 1 %: a third of the 3 % from the optimum the near-optimum claims allow

CONDITIONS = (
    Condition("open_loop", {"loop": "open", "observation_scale": 3.0}),
    Condition("open_loop_strong", {"loop": "open", "observation_scale": 20.0}),
    Condition("closed_loop", {"loop": "closed"}),
)


def _data(condition: Condition, seed: int, T: int, T_test: int):
    """Training and test (observations, actions), and the generating policy's predictor."""
    rng = np.random.default_rng(seed)
    if condition.loop == "open":
        system = random_innovation_policy(rng)
        o = slow_observations(rng, T + T_test + 200, 2, scale=float(condition.observation_scale))
        a = simulate_policy(system, o, rng, NOISE)
        o, a = o[200:], a[200:]  # stationary from the first training sample
    else:
        W, V = 0.1 * np.eye(4), 1.0 * np.eye(2)  # noisy observations: the policy's memory matters
        plant = random_plant(rng)
        system = lqg_controller(*plant, W, V)
        o, a, _ = closed_loop(plant, system, W, V, NOISE, T + T_test + 200, rng)
        o, a = o[200:], a[200:]
    return (o[:T], a[:T]), (o[T:], a[T:]), system


def _rms_ratio(errors: np.ndarray) -> float:
    return float(np.sqrt(np.mean(errors[BURN_IN:] ** 2)) / NOISE)


def _nfoursid_errors(train, test, order: int) -> np.ndarray:
    try:
        import pandas as pd
        from nfoursid.nfoursid import NFourSID
    except ImportError as exc:  # a peer, installed with the test extra
        raise ImportError("n4sid-optimum compares against the nfoursid package: pip install -e '.[test]'") from exc
    (o, a), (o_test, a_test) = train, test
    o_mean, a_mean = o.mean(axis=0), a.mean(axis=0)  # nfoursid assumes zero-mean data
    l = a.shape[1]
    columns = [f"o{i}" for i in range(o.shape[1])] + [f"a{i}" for i in range(l)]
    frame = pd.DataFrame(np.hstack([o - o_mean, a - a_mean]), columns=columns)
    peer = NFourSID(frame, output_columns=columns[-l:], input_columns=columns[:-l], num_block_rows=HORIZON)
    peer.subspace_identification()
    model, cov = peer.system_identification(rank=order)
    K, _ = kalman_predictor_gain(model.a, model.c, cov[l:, l:], cov[:l, :l], cov[l:, :l])
    return prediction_errors(model.a, model.b, model.c, model.d, K, [o_test - o_mean], [a_test - a_mean])


def run(condition: Condition, seed: int, scale: Scale) -> dict:
    T, T_test = int(scale.train_samples), int(scale.test_samples)
    train, test, system = _data(condition, seed, T, T_test)
    (o, a), (o_test, a_test) = train, test
    ratios: dict[str, float] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)  # a diverging estimate scores what it scores
        policy = N4SIDPolicy().fit(Trajectory(t=np.arange(T) * 0.01, observations=o, actions=a))
        test_trajectory = Trajectory(t=np.arange(T_test) * 0.01, observations=o_test, actions=a_test)
        ratios["lab"] = _rms_ratio(policy.predict_actions(test_trajectory) - a_test)
        order = int(policy.order_)
        # The lab's estimators at the subspace level, in the policy's standardised units.
        so, sa = Standardizer(o), Standardizer(a)
        us, ys, us_test, ys_test = [so(o)], [sa(a)], [so(o_test)], [sa(a_test)]

        def ratio(model) -> float:
            errors = prediction_errors(model.A, model.B, model.C, model.D, model.K, us_test, ys_test) * sa.scale
            return _rms_ratio(errors)

        start = pbsid(us, ys, HORIZON, order)
        ratios["subspace"] = ratio(start)
        ratios["refined_from_z0"] = ratio(refine_prediction_error(start, us, ys, skip=0))
        ratios["n4sid"] = ratio(n4sid(us, ys, HORIZON, order))
        ratios["nfoursid"] = _rms_ratio(_nfoursid_errors(train, test, order))
    ratios["true"] = _rms_ratio(prediction_errors(*system, [o_test], [a_test]))
    return {"curves": {f"rmse_ratio_{name}": [ratios[name]] for name in ESTIMATORS},
            "metrics": {"order": float(order), "true_order": float(system[0].shape[0]),
                        "predictor_radius": float(policy.predictor_radius_)}}


def _ratios(records: Records, condition: str, estimator: str) -> np.ndarray:
    return records.curve(condition, f"rmse_ratio_{estimator}")[:, 0]


def _near_optimum(records: Records, condition: str):
    ratios = _ratios(records, condition, "lab")
    return compare_median_to(ratios, NEAR_OPTIMUM, claim="less"), {
        "lab_rmse_over_optimum": median_ci(ratios), "true_rmse_over_optimum": median_ci(_ratios(records, condition, "true"))}


def _near_rule(condition: str, optimum: str) -> str:
    return (f"median over systems of the held-out one-step RMSE over {optimum}: its two-sided 95 % "
            f"order-statistic interval below {NEAR_OPTIMUM} (level 5 %; {NEAR_OPTIMUM}: 3 % from the optimum, where "
            f"23-30 parameters on 2500 samples cost about 0.5 %) ({condition})")


@claim("n4sid_open_loop_near_optimum",
       "The lab's N4SID policy predicts held-out actions of a known open-loop policy almost as well as its Kalman "
       "predictor (issue 19, item 6).",
       expected=_near_rule("open_loop", "the innovation's standard deviation"))
def open_loop_near_optimum(records: Records):
    return _near_optimum(records, "open_loop")


@claim("n4sid_closed_loop_near_optimum",
       "In closed loop, the LfD case, the lab's N4SID policy predicts a known LQG controller's actions almost as well "
       "as its Kalman predictor.",
       expected=_near_rule("closed_loop", "the action noise's standard deviation"))
def closed_loop_near_optimum(records: Records):
    return _near_optimum(records, "closed_loop")


@claim("n4sid_not_worse_than_nfoursid",
       "The lab's N4SID policy predicts at least as well as the nfoursid package's estimate on the same data.",
       expected=f"non-inferiority, in every condition: the two-sided 95 % order-statistic interval of the median over "
                f"systems of the paired RMSE ratio lab / nfoursid below {1 + NOT_WORSE_MARGIN:g} (level 5 % each; "
                f"margin {100 * NOT_WORSE_MARGIN:g} %: a third of the 3 % from the optimum the near-optimum claims allow)")
def not_worse_than_nfoursid(records: Records):
    ratios = {c: _ratios(records, c, "lab") / _ratios(records, c, "nfoursid") for c in records.conditions}
    decision = all_of({c: compare_median_to(r, 1.0 + NOT_WORSE_MARGIN, claim="less") for c, r in ratios.items()})
    return decision, {f"{c}_lab_over_nfoursid": median_ci(r) for c, r in ratios.items()}


def aggregates(records: Records) -> dict:
    """Per condition and estimator: the median RMSE over the optimum's (95 % CI), its mean and
    worst; the orders chosen beside the true ones."""
    table = {}
    for condition in records.conditions:
        table[condition] = {name: {**median_ci(_ratios(records, condition, name)),
                                   "mean": mean_ci(_ratios(records, condition, name))["mean"],
                                   "worst": float(np.max(_ratios(records, condition, name)))}
                            for name in ESTIMATORS}
        table[condition]["orders_chosen"] = records.metric(condition, "order").tolist()
        table[condition]["true_orders"] = records.metric(condition, "true_order").tolist()
    return {"rmse_over_optimum": table}


def figure_ratios(records: Records, out_dir):
    """Each estimator's RMSE over the optimum's, one dot per system, per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conditions = list(records.conditions)
    fig, axes = plt.subplots(1, len(conditions), figsize=(4.2 * len(conditions), 4.0), dpi=120, sharey=True)
    axes = np.atleast_1d(axes)
    jitter = np.random.default_rng(0)  # dot placement only
    for ax, condition in zip(axes, conditions):
        for k, name in enumerate(ESTIMATORS):
            values = _ratios(records, condition, name)
            ax.scatter(k + jitter.uniform(-0.15, 0.15, values.size), np.minimum(values, 10.0), s=12, alpha=0.7)
            ax.hlines(np.median(values), k - 0.3, k + 0.3, color="k", lw=1.5)
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_xticks(range(len(ESTIMATORS)), ESTIMATORS, rotation=40, ha="right")
        ax.set_yscale("log")
        ax.set_title(condition)
    axes[0].set_ylabel("held-out one-step RMSE / optimum (capped at 10)")
    fig.suptitle("N4SID estimates against the Kalman predictor of the known policy (bar: median)")
    fig.tight_layout()
    return [save_figure(fig, out_dir / "rmse_over_optimum.png")]


def readme_paragraph(metrics: dict) -> str:
    """README's paragraph on N4SID against the optimum, every number read from ``metrics``."""
    table = metrics["metrics"]["rmse_over_optimum"]
    claims = {c["id"]: c["verdict"] for c in metrics["claims"]}
    runs = metrics["runs"]["per_condition"].values()
    systems = f"{min(runs)}" if min(runs) == max(runs) else f"{min(runs)}-{max(runs)}"
    scale = {c.name: c.params.get("observation_scale") for c in CONDITIONS}

    def median(condition: str, estimator: str = "lab") -> str:
        return f"{table[condition][estimator]['median']:.3f}"

    def worst(condition: str, estimator: str = "lab") -> str:
        return f"(worst {table[condition][estimator]['worst']:.2f})"

    def loops(verdict: str) -> str:
        return " and ".join(loop for loop in ("open", "closed") if claims[f"n4sid_{loop}_loop_near_optimum"] == verdict)

    near, far, open_question = loops("holds"), loops("fails"), loops("undecided")
    margin = f"{100 * NOT_WORSE_MARGIN:g} %"
    readings = ([f"the lab's median below {NEAR_OPTIMUM:g} in {near} loop"] if near else []) + \
               ([f"not below {NEAR_OPTIMUM:g} in {far} loop"] if far else []) + \
               ([f"undecided against {NEAR_OPTIMUM:g} in {open_question} loop"] if open_question else []) + \
               [{"holds": f"not more than {margin} worse than nfoursid's, paired, in every condition",
                 "fails": f"more than {margin} worse than nfoursid's, paired, in some condition",
                 "undecided": f"undecided whether it is not more than {margin} worse than nfoursid's, paired, in "
                              "every condition"
                 }[claims["n4sid_not_worse_than_nfoursid"]]]
    held = sum(v == "holds" for v in claims.values())
    verdict = (f"all {len(claims)} of its claims hold" if held == len(claims)
               else claims_tally(metrics["claims"], owner="its"))
    peer = " / ".join(median(c, "nfoursid") for c in ("open_loop", "open_loop_strong", "closed_loop"))
    return (
        f"**`n4sid-optimum`** (a lab investigation, issue 19): the N4SID policy learner against the optimal predictor "
        f"of known linear policies (`lab/learners/policy_id/known_systems.py`), with its variants and the `nfoursid` "
        f"package on the same data; {verdict} ({', '.join(readings[:-1])}, and {readings[-1]}). Median held-out "
        f"one-step RMSE over the optimum's, {systems} systems each: {median('open_loop')} in open loop with "
        f"observations {scale['open_loop'] / NOISE:g}x the innovation {worst('open_loop')}, "
        f"{median('open_loop_strong')} with observations {scale['open_loop_strong'] / NOISE:g}x "
        f"{worst('open_loop_strong')}, {median('closed_loop')} in closed loop {worst('closed_loop')}; nfoursid "
        f"{peer}. Refining on the predictor's start-up from z = 0 as well, the lab's default before this issue, gave "
        f"{median('open_loop', 'refined_from_z0')} {worst('open_loop', 'refined_from_z0')} and "
        f"{median('open_loop_strong', 'refined_from_z0')} {worst('open_loop_strong', 'refined_from_z0')} in open loop."
    )


EXPERIMENT = Experiment(
    name="n4sid-optimum",
    figure="lab investigation (issue 19)",
    description=(
        "The lab's N4SID policy learner, its subspace and refinement variants and the nfoursid package fitted on "
        "data from known linear policies (open loop, and an LQG controller in closed loop), each scored by its "
        "held-out one-step RMSE over the optimal predictor's."
    ),
    conditions=CONDITIONS,
    scales={
        "quick": Scale("quick", seeds=2, params={"train_samples": 600, "test_samples": 1000}),
        "full": Scale("full", seeds=20, params={"train_samples": 2500, "test_samples": 5000}),
    },
    run=run,
    figures=(figure_ratios,),
    claims=(open_loop_near_optimum, closed_loop_near_optimum, not_worse_than_nfoursid),
    aggregates=aggregates,
    summary=readme_paragraph,
    golden=GoldenTolerance(atol=0.0, rtol=1e-6, why="deterministic; the refinement stops at relative tolerance 1e-10 "
                                                    "or after 30 iterations, a fixed path: a last-bit BLAS difference "
                                                    "moves a ratio far less than 1e-6"),
)


if __name__ == "__main__":
    from lab.harness.runner import experiment_script_main

    sys.exit(experiment_script_main(EXPERIMENT.name))
