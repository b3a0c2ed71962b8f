"""Learners from outside the lab (``lab.learners.policy_id.external``) and ``lab run NAME
--learner SPEC``: a regressor over a window recovers a known linear policy, a class with the
policy face is fitted and filtered as the lab's own, bad specs are refused by name, and in a
sweep the user's learner is scored beside the built-in ones, on the same data, without
recomputing them, and outside the claims."""

from __future__ import annotations

import hashlib
import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from lab.data import Trajectory
from lab.harness.experiment import SettingError
from lab.harness.registry import get_experiment
from lab.harness.report import render_report
from lab.harness.runner import run_experiment
from lab.harness.store import RunStore
from lab.learners.policy_id.external import (ExternalPolicy, LearnerSpecError, WindowRegressorPolicy, learner_label,
                                             make_learner, takes_targets)
from lab.learners.policy_id.policies import PolicyLearner

sklearn = pytest.importorskip("sklearn")
ROOT = Path(__file__).resolve().parents[1]


def linear_demo(seed: int = 0, steps: int = 400, lagged: bool = False) -> Trajectory:
    """``a_k = 2 o_k[0] - o_k[1] - 0.5 a_{k-1}`` (+ ``0.3 o_{k-1}[0]`` when ``lagged``), exactly."""
    rng = np.random.default_rng(seed)
    o, a = rng.normal(size=(steps, 2)), np.zeros((steps, 1))
    for k in range(steps):
        previous_a = a[k - 1, 0] if k else 0.0
        previous_o = o[k - 1, 0] if k else o[0, 0]
        a[k, 0] = 2 * o[k, 0] - o[k, 1] - 0.5 * previous_a + (0.3 * previous_o if lagged else 0.0)
    return Trajectory(t=np.arange(steps) * 0.1, observations=o, actions=a)


def test_a_regressor_over_a_window_recovers_a_known_linear_policy():
    from sklearn.linear_model import LinearRegression

    demo = linear_demo()
    policy = WindowRegressorPolicy(LinearRegression(), window=1).fit([demo])
    np.testing.assert_allclose(policy.regressor_.coef_, [2.0, -1.0, -0.5], atol=1e-10)
    np.testing.assert_allclose(policy.predict_actions(demo)[1:], demo.actions[1:], atol=1e-10)

    lagged = linear_demo(1, lagged=True)
    short = WindowRegressorPolicy(LinearRegression(), window=1).fit([lagged])
    wide = WindowRegressorPolicy(LinearRegression(), window=2).fit([lagged])
    # inputs [o_k, o_{k-1}, a_{k-1}, a_{k-2}]: the lagged term is found, the rest is zero
    np.testing.assert_allclose(wide.regressor_.coef_, [2.0, -1.0, 0.3, 0.0, -0.5, 0.0], atol=1e-10)
    assert np.abs(wide.predict_actions(lagged)[2:] - lagged.actions[2:]).max() < 1e-9
    assert np.abs(short.predict_actions(lagged)[2:] - lagged.actions[2:]).max() > 0.1  # a window of 1 cannot


def test_a_window_policy_filters_as_it_predicts_and_never_fits_its_template():
    from sklearn.neighbors import KNeighborsRegressor

    template = KNeighborsRegressor(n_neighbors=3)
    policy = WindowRegressorPolicy(template, window=3).fit([linear_demo(2)])
    test = linear_demo(3, steps=50)
    predicted = policy.predict_actions(test)
    policy.reset()
    looped = []
    for o, a in zip(test.observations, test.actions):
        looped.append(policy.act(o))
        policy.observe(a)
    np.testing.assert_allclose(np.array(looped), predicted, rtol=0, atol=0)
    assert not hasattr(template, "n_samples_fit_")  # the template stays unfitted; each fit fits a copy
    assert policy.clone().regressor is template and not hasattr(policy.clone(), "regressor_")
    with pytest.raises(ValueError, match=r"trajectory 0 has 3 samples; WindowRegressorPolicy with window=3 needs "
                                         r"at least 4"):
        WindowRegressorPolicy(template, window=3).fit([linear_demo(4, steps=3)])


POLICY_FACE_MODULE = '''
import numpy as np

made = []


class Echo:
    """Acts with the last executed action scaled by its seed's gain (a seeded learner)."""

    def __init__(self, seed=0):
        self.seed, self.gain = seed, 1.0 + seed
        made.append(seed)

    def fit(self, demos, targets=None):
        self.fitted_on = sum(len(t.actions) for t in demos)
        self.labelled = targets is not None
        return self

    def reset(self):
        self.last = np.zeros(1)

    def act(self, observation):
        return self.gain * self.last

    def observe(self, action):
        self.last = np.asarray(action, dtype=float)


class NoTargets(Echo):
    def fit(self, demos):
        return self


class Wrong(Echo):
    def act(self, observation):
        return np.zeros(3)


def not_a_learner():
    return object()


class History(Echo):
    def fit(self, demos, targets=None):
        super().fit(demos, targets)
        return {"loss": [1.0, 0.5]}  # a training history, as some libraries return


def forest():
    from sklearn.ensemble import RandomForestRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return make_pipeline(StandardScaler(), RandomForestRegressor(n_estimators=5))
'''


@pytest.fixture
def user_module(tmp_path):
    path = tmp_path / "user_learners.py"
    path.write_text(textwrap.dedent(POLICY_FACE_MODULE))
    return path


def test_a_class_with_the_policy_face_is_fitted_seeded_and_filtered_like_the_labs(user_module):
    learner = make_learner(f"{user_module}:Echo", seed=2)
    assert isinstance(learner, ExternalPolicy) and isinstance(learner, PolicyLearner)
    demo = linear_demo(steps=20)
    learner.fit([demo])
    assert learner.learner_.fitted_on == 20 and learner.learner_.seed == 2
    predicted = learner.predict_actions(demo)
    np.testing.assert_array_equal(predicted[1:], 3.0 * demo.actions[:-1])  # teacher forcing: the recorded actions
    assert takes_targets(learner)
    learner.fit([demo], targets=[demo.actions * 2])
    assert learner.learner_.labelled
    fresh = learner.clone()
    assert fresh is not learner and not hasattr(fresh, "learner_")
    assert not takes_targets(make_learner(f"{user_module}:NoTargets"))
    with pytest.raises(ValueError, match="NoTargets.fit takes no targets"):
        make_learner(f"{user_module}:NoTargets").fit([demo], targets=[demo.actions])
    wrong = make_learner(f"{user_module}:Wrong").fit([demo])
    with pytest.raises(ValueError, match=r"Wrong.act returned .*expected 1 finite number"):
        wrong.predict_actions(demo)


def test_a_fit_that_returns_something_else_keeps_the_fitted_learner(user_module):
    learner = make_learner(f"{user_module}:History").fit([linear_demo(steps=20)])
    assert learner.learner_.fitted_on == 20 and learner.predict_actions(linear_demo(steps=5)).shape == (5, 1)


def test_every_unset_random_state_of_a_pipeline_is_the_runs_seed(user_module):
    demo, test = linear_demo(5), linear_demo(6, steps=50)
    a, b = (make_learner(f"{user_module}:forest", seed=7) for _ in range(2))
    assert a.regressor.get_params()["randomforestregressor__random_state"] == 7
    np.testing.assert_array_equal(a.fit([demo]).predict_actions(test), b.fit([demo]).predict_actions(test))
    other = make_learner(f"{user_module}:forest", seed=8).fit([demo]).predict_actions(test)
    assert not np.array_equal(other, a.predict_actions(test))


def test_a_regressor_spec_is_wrapped_with_the_runs_seed():
    learner = make_learner("sklearn.ensemble:RandomForestRegressor", seed=7, window=2)
    assert isinstance(learner, WindowRegressorPolicy) and learner.window == 2
    assert learner.regressor.random_state == 7
    assert learner_label("sklearn.ensemble:RandomForestRegressor") == "RandomForestRegressor"


@pytest.mark.parametrize("spec, message", [
    ("ridge", "is not of the form 'package.module:Name' or 'path/to/file.py:Name'"),
    ("no_such_package_xyz.mod:Thing", "importing 'no_such_package_xyz.mod' failed"),
    ("{dir}/missing.py:Thing", "no file .*missing.py"),
    ("{module}:Missing", "has no 'Missing'"),
    ("{module}:made", "'made' is a list, not a class or factory"),
    ("{module}:not_a_learner", "made a object, which has no fit, reset, act, observe"),
])
def test_bad_specs_are_refused_naming_the_spec_and_the_reason(user_module, spec, message):
    spec = spec.format(dir=user_module.parent, module=user_module)
    with pytest.raises(LearnerSpecError, match=message):
        make_learner(spec)


# ------------------------------------------------------------------------------ in a sweep


def test_a_users_learner_is_scored_beside_the_labs_on_the_same_data_without_recomputing_them(
        tmp_path, toy_experiments, user_module, capsys):
    out = tmp_path / "out"
    run_experiment("toy-learners", quick=True, out_dir=out, progress=False)
    builtin = sorted((out / "toy-learners" / "runs" / "demonstration").glob("*.json"))
    before = [p.read_bytes() for p in builtin]

    specs = ["lab.learners.policy_id.reactive:MeanPolicy", "sklearn.linear_model:LinearRegression"]
    metrics, result = run_experiment("toy-learners", quick=True, out_dir=out, progress=False, jobs=2, learners=specs)
    assert (result.ran, result.skipped) == (6, 3)  # 3 seeds of each added learner; the lab's records kept
    assert [p.read_bytes() for p in builtin] == before
    rows = {row["learner"]: row for row in metrics["learners"]}
    assert list(rows) == ["mean", "ridge", "MeanPolicy", "LinearRegression"]
    assert rows["LinearRegression"]["source"] == "sklearn.linear_model:LinearRegression"
    # The lab's MeanPolicy added from outside scores exactly as the built-in mean: the same data and seeds.
    assert rows["MeanPolicy"]["scores"]["rmse"] == rows["mean"]["scores"]["rmse"]
    assert rows["LinearRegression"]["scores"]["rmse"]["mean"] < rows["mean"]["scores"]["rmse"]["mean"] / 3
    report = render_report([metrics], out)
    assert "| LinearRegression | `sklearn.linear_model:LinearRegression` | 3 | " in report
    assert "| mean | lab | 3 | " in report
    record = json.loads((out / "toy-learners" / "runs" / "LinearRegression" / "0.json").read_text())
    from importlib.metadata import version
    installed = f"scikit-learn=={version('scikit-learn')}".encode()  # an installed distribution: its version
    assert record["code_parts"]["learner sklearn.linear_model:LinearRegression"] == hashlib.sha256(installed).hexdigest()[:16]
    assert record["versions"]["scikit-learn"] == version("scikit-learn")
    assert "LinearRegression" in metrics["added_metrics"] and "LinearRegression" not in metrics["metrics"]
    _, again = run_experiment("toy-learners", quick=True, out_dir=out, progress=False, learners=specs)
    assert again.ran == 0

    # lab status and lab results judge and read them when told of them
    import lab.results
    from lab.cli import main

    table = lab.results.load(out, "toy-learners", quick=True, learners=specs)
    assert table.groupby("condition").size().to_dict() == {"demonstration": 3, "MeanPolicy": 3, "LinearRegression": 3}
    assert set(table.state) == {"fresh"}
    assert list(lab.results.load(out, "toy-learners", quick=True).condition.unique()) == ["demonstration"]
    assert main(["status", "toy-learners", "--quick", "--out", str(out), "--learner", specs[1]]) == 0
    printed = capsys.readouterr().out
    assert f"--learner {specs[1]}` would compute 0 job(s) and keep 6" in printed


def test_editing_a_users_learner_recomputes_its_records_only(tmp_path, toy_experiments, user_module):
    out = tmp_path / "out"
    spec = f"{user_module}:Echo"
    first, _ = run_experiment("toy-learners", quick=True, out_dir=out, progress=False, learners=[spec])
    user_module.write_text(user_module.read_text().replace("1.0 + seed", "2.0 + seed"))
    second, result = run_experiment("toy-learners", quick=True, out_dir=out, progress=False, learners=[spec])
    assert result.ran == 3 and result.skipped == 3
    assert any(f"learner {spec}" in note for note in result.notes)
    # and the edited code is what ran (this process had imported the file before the edit)
    assert second["added_metrics"]["Echo"]["rmse_Echo"]["mean"] != first["added_metrics"]["Echo"]["rmse_Echo"]["mean"]
    user_module.write_text(user_module.read_text().replace('"""Acts with', '"""Now acts with'))  # prose only
    _, result = run_experiment("toy-learners", quick=True, out_dir=out, progress=False, learners=[spec])
    assert result.ran == 0


def test_a_failing_users_learner_fails_its_own_jobs_and_leaves_the_claims_to_the_labs(
        tmp_path, toy_experiments, user_module):
    out = tmp_path / "out"
    metrics, result = run_experiment("toy-learners", quick=True, out_dir=out, progress=False,
                                     learners=[f"{user_module}:Wrong"])
    assert len(result.failed) == 3 and {r["condition"] for r in result.failed} == {"Wrong"}
    (claim,) = metrics["claims"]
    assert claim["verdict"] == "holds" and "error" not in claim
    assert [row["learner"] for row in metrics["learners"]] == ["mean", "ridge"]
    assert RunStore(out / "toy-learners").read("Wrong", 0)["status"] == "failed"


def test_an_edited_package_module_and_its_parent_package_are_what_runs_next(tmp_path, toy_experiments, monkeypatch):
    """A learner from an importable package, edited between two sweeps of one process: the
    second sweep recomputes its records with the edited code (not the module imported first);
    an edit to the package's __init__.py counts too."""
    package = tmp_path / "src" / "edited_pkg_for_lab_test"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("SCALE = 1.0\n")
    (package / "learners.py").write_text(textwrap.dedent(POLICY_FACE_MODULE))
    monkeypatch.syspath_prepend(str(tmp_path / "src"))
    spec, out = "edited_pkg_for_lab_test.learners:Echo", tmp_path / "out"
    first, _ = run_experiment("toy-learners", quick=True, out_dir=out, progress=False, learners=[spec])
    (package / "learners.py").write_text((package / "learners.py").read_text().replace("1.0 + seed", "2.0 + seed"))
    second, result = run_experiment("toy-learners", quick=True, out_dir=out, progress=False, learners=[spec])
    assert result.ran == 3
    assert second["added_metrics"]["Echo"]["rmse_Echo"]["mean"] != first["added_metrics"]["Echo"]["rmse_Echo"]["mean"]
    (package / "__init__.py").write_text("SCALE = 2.0\n")
    _, result = run_experiment("toy-learners", quick=True, out_dir=out, progress=False, learners=[spec])
    assert result.ran == 3 and any("learner edited_pkg_for_lab_test" in note for note in result.notes)


def test_the_window_is_a_parameter_of_a_regressors_condition_only(toy_experiments, user_module):
    experiment = get_experiment("toy-learners").with_learners(
        [f"{user_module}:Echo", "sklearn.linear_model:LinearRegression"], window=3)
    echo, regression = experiment.added_conditions
    assert echo.params == {"learner": f"{user_module}:Echo"}
    assert regression.params == {"learner": "sklearn.linear_model:LinearRegression", "window": 3}
    with pytest.raises(SettingError, match="--learner-window is the window of a regressor given with --learner"):
        get_experiment("toy-learners").with_learners([], window=2)


@pytest.mark.parametrize("name, learner_table_scores", [
    ("slotcar", {"rmse", "nrmse", "closed_laps", "closed_command_rmse"}),
    ("moth", {"rmse", "nrmse", "closed_flown_s", "closed_collided"}),
    ("arm-pole-dual", {"balance_s", "rmse", "nrmse", "dagger_balance_s"}),
])
def test_each_experiments_learner_table_reads_its_committed_records(name, learner_table_scores):
    from lab.harness.aggregate import Records
    from lab.harness.sweep import job_states

    experiment = get_experiment(name)
    store = RunStore(ROOT / "full_results" / name)
    records = Records(experiment, [s.record for s in job_states(experiment, experiment.scale("full"), store)
                                   if s.record is not None and s.record.get("status") == "ok"])
    rows = experiment.learner_table(records)
    assert [row["learner"] for row in rows] == [n for n in ("mean", "ridge", "kernel", "n4sid", "hsepsr")
                                                if n in {row["learner"] for row in rows}]
    assert len(rows) >= 4 and all(row["runs"] == 10 for row in rows)
    for row in rows:
        assert learner_table_scores - {"dagger_balance_s"} <= set(row["scores"])
        assert all(np.isfinite(score.get("mean", score.get("median", np.nan))) for score in row["scores"].values())
    if name == "moth":  # a rate, with the Wilson interval: never below 0
        assert all(row["scores"]["closed_collided"]["ci_low"] >= 0 for row in rows)


def test_learners_are_refused_before_any_job_runs(tmp_path, toy_experiments, user_module):
    out = tmp_path / "out"
    with pytest.raises(SettingError, match="'ridge', as is the lab's learner 'ridge'"):
        run_experiment("toy-learners", quick=True, out_dir=out, progress=False,
                       learners=["lab.learners.policy_id.reactive:ridge"])
    with pytest.raises(SettingError, match="is named 'Echo', as is learner"):
        run_experiment("toy-learners", quick=True, out_dir=out, progress=False,
                       learners=[f"{user_module}:Echo", f"{user_module}:Echo"])
    with pytest.raises(SettingError, match="named 'Demonstration', as is the experiment's condition 'demonstration'"):
        get_experiment("toy-learners").with_learners(
            [f"{user_module}:Echo".replace(":Echo", ":Demonstration")])
    with pytest.raises(SettingError, match="scores no policy learner"):
        get_experiment("toy-sweep").with_learners([f"{user_module}:Echo"])
    assert not out.exists()
