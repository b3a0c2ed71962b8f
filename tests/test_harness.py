"""The experiment harness: engines agree, sweeps resume after SIGKILL, failures are recorded,
corrupt records are caught, claims are computed, the report and golden mechanism work."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lab.harness import Records, get_experiment, run_sweep
from lab.harness.stats import mean_ci, median_ci, proportion_ci
from lab.harness.bench import side_by_side
from lab.harness.fingerprint import code_text
from lab.harness.golden import compare
from lab.harness.report import claims_cell, decision_cell, duration, write_report
from lab.harness.runner import reproduce, run_experiment
from lab.harness.store import RecordError, RunStore
from lab.harness.sweep import ScaleMismatchError

FIXTURES = Path(__file__).parent / "fixtures" / "experiments"
ROOT = Path(__file__).resolve().parent.parent


def _lab(*args, env=None, **kwargs):
    return subprocess.run([sys.executable, "-m", "lab.cli", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, **kwargs)


def test_jobs_1_jobs_2_and_a_real_dask_local_cluster_give_the_same_curves(tmp_path):
    from distributed import LocalCluster

    outputs = {}
    for label, kwargs in {"serial": {"jobs": 1}, "joblib": {"jobs": 2}}.items():
        run_experiment("cartpole-noise", quick=True, out_dir=tmp_path / label, progress=False, **kwargs)
        outputs[label] = (tmp_path / label / "cartpole-noise" / "curves.csv").read_text()
    # A real cluster, started here and reached by its tcp:// address like a remote one.
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        run_experiment("cartpole-noise", quick=True, out_dir=tmp_path / "dask", progress=False,
                       scheduler=cluster.scheduler_address)
    outputs["dask"] = (tmp_path / "dask" / "cartpole-noise" / "curves.csv").read_text()
    assert outputs["serial"].count("\n") > 50
    assert outputs["joblib"] == outputs["serial"]
    assert outputs["dask"] == outputs["serial"]


def test_scheduler_local_cluster_starts_its_own_cluster(tmp_path, toy_experiments):
    metrics, result = run_experiment("toy-sweep", quick=True, out_dir=tmp_path, progress=False, jobs=2,
                                     scheduler="local-cluster")
    assert result.ran == 8 and not result.failed
    assert all(r["metrics"]["pid"] != os.getpid() for r in result.records)  # ran in worker processes


def test_a_sweep_killed_with_sigkill_resumes_without_losing_finished_jobs(tmp_path, toy_experiments):
    out = tmp_path / "killed"
    env = {"LAB_EXPERIMENTS_PATH": str(FIXTURES)}
    proc = subprocess.Popen([sys.executable, "-m", "lab.cli", "run", "toy-sweep", "--out", str(out), "--no-progress"],
                            env={**os.environ, **env}, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = out / "toy-sweep" / "runs"
    deadline = time.time() + 60
    while time.time() < deadline and len(list(runs.rglob("*.json"))) < 3:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {p: p.stat().st_mtime_ns for p in runs.rglob("*.json")}
    assert 3 <= len(finished) < 16, "the sweep must be caught part-way"
    for path in finished:  # every record on disk is complete
        assert json.loads(path.read_text())["status"] == "ok"

    result = _lab("run", "toy-sweep", "--out", str(out), "--no-progress", env=env)
    assert result.returncode == 0, result.stderr
    assert f"ran {16 - len(finished)} job(s), kept {len(finished)} recorded" in result.stdout
    for path, mtime in finished.items():  # the finished jobs were not run again
        assert path.stat().st_mtime_ns == mtime
    assert not [p for p in runs.rglob("*") if p.name.startswith(".")], "partial files remain"

    clean = tmp_path / "clean"
    run_experiment("toy-sweep", out_dir=clean, progress=False)
    assert (out / "toy-sweep" / "curves.csv").read_text() == (clean / "toy-sweep" / "curves.csv").read_text()


def _children(pid: int) -> set[int]:
    children = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            children.add(int(stat.parent.name))
    return children


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal and /proc are Linux's")
def test_no_worker_outlives_a_jobs_2_sweep_killed_with_sigkill(tmp_path, toy_experiments):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "lab.cli", "run", "toy-sweep", "--out", str(out), "--jobs", "2",
                             "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = out / "toy-sweep" / "runs"
    deadline = time.time() + 60
    while time.time() < deadline and len(list(runs.rglob("*.json"))) < 2:
        time.sleep(0.02)
    workers = _children(proc.pid)
    assert workers, "the sweep must have started its workers"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not [p for p in workers if _alive(p)], "processes of the killed sweep are still running"


def test_a_failing_job_is_recorded_the_rest_finish_and_the_exit_code_says_so(tmp_path, toy_experiments):
    result = _lab("run", "toy-failing", "--quick", "--out", str(tmp_path), "--no-progress",
                  env={"LAB_EXPERIMENTS_PATH": str(FIXTURES)})
    assert result.returncode == 1
    assert "FAILED boom seed 0" in result.stderr
    store = RunStore(tmp_path / "toy-failing")
    for seed in range(3):
        assert store.read("flat", seed)["status"] == "ok"
        failed = store.read("boom", seed)
        assert failed["status"] == "failed"
        assert "deliberate failure" in failed["error"] and "Traceback" in failed["traceback"]
    metrics = json.loads((tmp_path / "toy-failing" / "metrics.json").read_text())
    assert metrics["jobs"] == {"total": 6, "ok": 3, "failed": 3}

    report = write_report([metrics], tmp_path).read_text()  # what `lab reproduce` writes
    assert "| [toy-failing](#toy-failing) | none (harness test) | 0 / 0 / 0 of 0 | 3/6 | " in report
    assert "3 job(s) failed" in report and "deliberate failure in seed 0" in report


def test_report_gives_job_time_in_a_readable_unit():
    assert [duration(s) for s in (0.04, 75.0, 17074.0)] == ["0.0 s", "1 min", "4.7 h"]


def test_the_reproduce_wall_time_is_that_of_the_last_sweep_that_ran_every_job(tmp_path, toy_experiments):
    """Writing the outputs again from kept records (0 jobs run) keeps the full sweep's wall
    time; rerunning only some jobs leaves none to show (no sweep ran them all together)."""
    first, _ = run_experiment("toy-sweep", quick=True, out_dir=tmp_path, progress=False)
    assert first["jobs_run"] == first["jobs"]["total"] and first["reproduce_wall_s"] == first["wall_time_s"]
    again, _ = run_experiment("toy-sweep", quick=True, out_dir=tmp_path, progress=False)
    assert again["jobs_run"] == 0 and again["reproduce_wall_s"] == first["wall_time_s"] != again["wall_time_s"]
    report = write_report([again], tmp_path).read_text()
    assert f"| {duration(first['wall_time_s'])} |" in report and "jobs run)" not in report
    RunStore(tmp_path / "toy-sweep").path("up", 2).unlink()
    partial, _ = run_experiment("toy-sweep", quick=True, out_dir=tmp_path, progress=False)
    assert partial["jobs_run"] == 1 and partial["reproduce_wall_s"] is None
    assert "(1 of 8 jobs run)" in write_report([partial], tmp_path).read_text()
    # Fewer seeds than the sweep that ran them all: nothing to inherit.
    full, _ = run_experiment("toy-sweep", quick=True, out_dir=tmp_path / "b", progress=False)
    fewer, _ = run_experiment("toy-sweep", quick=True, seeds=2, out_dir=tmp_path / "b", progress=False)
    assert full["reproduce_wall_s"] is not None and fewer["jobs_run"] == 0 and fewer["reproduce_wall_s"] is None


def test_a_second_run_into_a_folder_in_use_is_refused_and_touches_nothing(tmp_path, toy_experiments):
    """Two runs into one --out: the second says the folder is in use, by whom, and leaves the
    first's files alone (its in-flight partial writes included); once the holder is gone, even
    by SIGKILL, the lock is free and its dead partial files are cleared."""
    root = tmp_path / "toy-sweep"
    (root / "runs" / "up").mkdir(parents=True)
    in_flight = root / "runs" / "up" / ".2.json.abc.partial"
    in_flight.write_text('{"half": ')
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from pathlib import Path; from lab.harness.store import folder_lock\n"
        f"with folder_lock(Path({str(root)!r})):\n    print('held', flush=True); time.sleep(60)")],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        refused = _lab("run", "toy-sweep", "--quick", "--out", str(tmp_path), "--no-progress")
        assert refused.returncode == 2
        assert f"is in use by another lab run (pid {holder.pid} on" in refused.stderr
        assert "Traceback" not in refused.stderr
        assert in_flight.exists() and not (root / "metrics.json").exists()
        assert not list((root / "runs").rglob("*.json"))
    finally:
        holder.kill()
        holder.wait()
    done = _lab("run", "toy-sweep", "--quick", "--out", str(tmp_path), "--no-progress")
    assert done.returncode == 0, done.stderr
    assert not in_flight.exists() and (root / "metrics.json").exists()


def test_failed_jobs_are_retried_on_the_next_run(tmp_path, toy_experiments):
    experiment = get_experiment("toy-failing")
    first = run_sweep(experiment, experiment.scale("quick"), tmp_path, progress=False)
    second = run_sweep(experiment, experiment.scale("quick"), tmp_path, progress=False)
    assert (first.ran, second.ran, second.skipped) == (6, 3, 3)


def test_a_truncated_record_is_named_and_recomputed_never_aggregated(tmp_path, toy_experiments):
    experiment = get_experiment("toy-sweep")
    scale = experiment.scale("quick")
    run_sweep(experiment, scale, tmp_path, progress=False)
    store = RunStore(tmp_path / "toy-sweep")
    victim = store.path("up", 2)
    good = victim.read_text()
    victim.write_text(good[: len(good) // 2])
    with pytest.raises(RecordError, match=str(victim)):
        store.read("up", 2)
    with pytest.warns(UserWarning, match=f"{victim}.*recomputing"):
        result = run_sweep(experiment, scale, tmp_path, progress=False)
    assert result.ran == 1 and result.skipped == 7
    recomputed, original = json.loads(victim.read_text()), json.loads(good)
    recomputed.pop("wall_time_s"), original.pop("wall_time_s")
    recomputed["metrics"].pop("pid"), original["metrics"].pop("pid")
    assert recomputed == original


def _drop_curves(r):
    r.pop("curves")


def _cut_curve(r):
    r["curves"]["value"] = r["curves"]["value"][:3]


def _drop_metrics(r):
    r.pop("metrics")


def _text_metric(r):
    r["metrics"]["final"] = "1.5"


def _failed_without_error(r):
    r["status"] = "failed"


def _lost_metric(r):
    r["metrics"].pop("final")


def _lost_curve(r):
    r["curves"] = {}


@pytest.mark.parametrize("damage, named", [
    (_drop_curves, "no 'curves' object"), (_cut_curve, r"curves\['value'\] has 3 points, but the scale runs 5 trials"),
    (_drop_metrics, "no 'metrics' object"), (_text_metric, r"metrics\['final'\] is '1.5', expected a number"),
    (_failed_without_error, "failed record has no 'error'"),
    (_lost_metric, "has no 'final', unlike the other 3 records of condition 'up'"),
    (_lost_curve, "has no 'value', unlike the other 3 records of condition 'up'"),
])
def test_a_damaged_but_readable_record_is_named_and_recomputed(tmp_path, toy_experiments, damage, named):
    """Valid JSON, wrong content: never aggregated on fewer points, never a failure of every
    later run; named with its file and what is wrong, and computed again."""
    experiment = get_experiment("toy-sweep")
    scale = experiment.scale("quick")
    run_sweep(experiment, scale, tmp_path, progress=False)
    victim = RunStore(tmp_path / "toy-sweep").path("up", 2)
    good = json.loads(victim.read_text())
    damaged = json.loads(victim.read_text())
    damage(damaged)
    victim.write_text(json.dumps(damaged))
    with pytest.warns(UserWarning, match=f"{victim}: .*{named}.*recomputing"):
        metrics, result = run_experiment("toy-sweep", quick=True, out_dir=tmp_path, progress=False)
    assert result.ran == 1 and result.skipped == 7
    recomputed = json.loads(victim.read_text())
    assert recomputed["curves"] == good["curves"] and recomputed["metrics"]["final"] == good["metrics"]["final"]
    assert metrics["metrics"]["up"]["final"]["n"] == 4


def test_a_figure_that_fails_mid_write_leaves_the_old_one_and_no_partial_file(tmp_path, toy_experiments, monkeypatch):
    import matplotlib.figure

    from lab.harness.plots import learning_curves

    run_sweep(get_experiment("toy-sweep"), get_experiment("toy-sweep").scale("quick"), tmp_path, progress=False)
    store = RunStore(tmp_path / "toy-sweep")
    records = Records(get_experiment("toy-sweep"), [store.read(c, s) for c in ("flat", "up") for s in range(4)])
    path = tmp_path / "figs" / "value.png"
    learning_curves(records, "value", path, title="t", xlabel="x", ylabel="y")
    before = path.read_bytes()
    assert before.startswith(b"\x89PNG")
    real = matplotlib.figure.Figure.savefig

    def dies_half_way(self, file, **kwargs):
        file.write(before[:100])
        raise KeyboardInterrupt  # as a kill would stop it

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", dies_half_way)
    with pytest.raises(KeyboardInterrupt):
        learning_curves(records, "value", path, title="changed", xlabel="x", ylabel="y")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", real)
    assert path.read_bytes() == before
    assert [p.name for p in path.parent.iterdir()] == ["value.png"]


def test_a_figure_draws_the_conditions_asked_for_and_refuses_an_empty_choice(tmp_path, toy_experiments):
    """A figure titled for some conditions (a one-fit figure, say) whose conditions have no
    records must not fall back to drawing every condition."""
    from lab.harness.plots import bars, learning_curves

    run_sweep(get_experiment("toy-sweep"), get_experiment("toy-sweep").scale("quick"), tmp_path, progress=False)
    store = RunStore(tmp_path / "toy-sweep")
    records = Records(get_experiment("toy-sweep"), [store.read(c, s) for c in ("flat", "up") for s in range(4)])
    drawn = learning_curves(records, "value", tmp_path / "up.png", conditions=["up"], title="t", ylabel="y")
    assert drawn.read_bytes().startswith(b"\x89PNG")
    for draw in (learning_curves, bars):
        with pytest.raises(ValueError, match="no condition to draw"):
            draw(records, "value" if draw is learning_curves else "final", tmp_path / "none.png", conditions=[],
                 title="t", ylabel="y")
    assert not (tmp_path / "none.png").exists()


def _experiment_from_source(tmp_path, monkeypatch, name: str, source: str):
    """Experiment ``name`` from ``source``, written as an experiment file in a folder on
    LAB_EXPERIMENTS_PATH."""
    folder = tmp_path / "exp"
    folder.mkdir()
    (folder / f"{name.replace('-', '_')}.py").write_text(source)
    monkeypatch.setenv("LAB_EXPERIMENTS_PATH", str(folder))
    return get_experiment(name)


_BAD_RECORDS = """
from lab.harness import Condition, Experiment, Scale

def run(condition, seed, scale):
    if condition.name == "text_metric":
        return {"curves": {"v": [1.0, 2.0]}, "metrics": {"final": "2.0"}}
    return {"curves": {"v": [1.0]}, "metrics": {"final": 1.0}}  # one point of the scale's two trials

EXPERIMENT = Experiment(name="toy-bad-records", figure="none (harness test)", description="bad records",
                        conditions=(Condition("text_metric", {}), Condition("short_curve", {})),
                        scales={name: Scale(name, seeds=1, params={"trials": 2}) for name in ("quick", "full")},
                        run=run)
"""


def test_a_job_that_returns_a_record_the_store_would_refuse_fails_once_saying_why(tmp_path, monkeypatch):
    experiment = _experiment_from_source(tmp_path, monkeypatch, "toy-bad-records", _BAD_RECORDS)
    result = run_sweep(experiment, experiment.scale("quick"), tmp_path / "out", progress=False)
    errors = {r["condition"]: r["error"] for r in result.failed}
    assert "metrics['final'] is '2.0', expected a number" in errors["text_metric"]
    assert "curves['v'] has 1 points, but the scale runs 2 trials" in errors["short_curve"]
    again = run_sweep(experiment, experiment.scale("quick"), tmp_path / "out", progress=False)
    assert again.ran == 2  # failed records are retried, not refused as unreadable


_KILLS_ITS_WORKER = """
import os, signal
from lab.harness import Condition, Experiment, Scale

def run(condition, seed, scale):
    if condition.name == "killer":
        os.kill(os.getpid(), signal.SIGTERM)  # as the OOM killer or a user would
    return {"curves": {"v": [float(seed)]}, "metrics": {"final": float(seed)}}

EXPERIMENT = Experiment(name="toy-kills-its-worker", figure="none (harness test)", description="a worker dies",
                        conditions=(Condition("killer", {}), Condition("fine", {})),
                        scales={name: Scale(name, seeds=3, params={"trials": 1}) for name in ("quick", "full")},
                        run=run)
"""


def test_a_job_that_kills_its_worker_fails_alone_and_the_others_finish(tmp_path, monkeypatch):
    """Was: one loky worker killed by SIGTERM aborted the whole sweep (TerminatedWorkerError)."""
    experiment = _experiment_from_source(tmp_path, monkeypatch, "toy-kills-its-worker", _KILLS_ITS_WORKER)
    result = run_sweep(experiment, experiment.scale("quick"), tmp_path / "out", jobs=2, progress=False)
    assert sorted((r["condition"], r["seed"]) for r in result.failed) == [("killer", s) for s in range(3)]
    assert all("worker lost" in r["error"] for r in result.failed)
    fine = sorted((r["seed"], r["metrics"]["final"]) for r in result.records if r["condition"] == "fine")
    assert fine == [(0, 0.0), (1, 1.0), (2, 2.0)]
    store = RunStore(tmp_path / "out" / experiment.name)
    assert all(store.read("fine", s)["status"] == "ok" for s in range(3))


def test_records_of_another_scale_are_never_overwritten_silently(tmp_path, toy_experiments):
    experiment = get_experiment("toy-sweep")
    run_sweep(experiment, experiment.scale("full", seeds=4), tmp_path, progress=False)
    before = (tmp_path / "toy-sweep" / "runs" / "up" / "0.json").read_text()
    with pytest.raises(ScaleMismatchError, match=r"scale 'full'.*--force"):
        run_sweep(experiment, experiment.scale("quick"), tmp_path, progress=False)
    assert (tmp_path / "toy-sweep" / "runs" / "up" / "0.json").read_text() == before
    result = run_sweep(experiment, experiment.scale("quick"), tmp_path, progress=False, force=True)
    assert result.ran == 8 and result.skipped == 0


def test_records_computed_by_other_code_are_recomputed(tmp_path, monkeypatch):
    source = (FIXTURES / "toy_sweep.py").read_text()
    folder = tmp_path / "experiments"
    folder.mkdir()
    (folder / "toy_sweep.py").write_text(source)
    monkeypatch.setenv("LAB_EXPERIMENTS_PATH", str(folder))
    from lab.harness import registry

    experiment = registry.load_file(folder / "toy_sweep.py")
    run_sweep(experiment, experiment.scale("quick"), tmp_path / "out", progress=False)
    # Prose (a comment, an edited docstring) is not code: the records stay.
    reworded = source.replace('"""', '"""Reworded. ', 1) + "\n# a remark\n"
    assert reworded != source
    (folder / "toy_sweep.py").write_text(reworded)
    registry._CACHE.clear()
    result = run_sweep(registry.load_file(folder / "toy_sweep.py"), experiment.scale("quick"),
                       tmp_path / "out", progress=False)
    assert result.ran == 0 and result.skipped == 8
    # Code the job does not use (a constant, a claim) is not the job's code either.
    (folder / "toy_sweep.py").write_text(source.replace("up > flat, {", "up >= flat, {") + "\nUNUSED_CONSTANT = 1\n")
    registry._CACHE.clear()
    result = run_sweep(registry.load_file(folder / "toy_sweep.py"), experiment.scale("quick"),
                       tmp_path / "out", progress=False)
    assert result.ran == 0 and result.skipped == 8
    (folder / "toy_sweep.py").write_text(source.replace("size=scale.trials)", "size=scale.trials) + 0.0"))
    registry._CACHE.clear()
    changed = registry.load_file(folder / "toy_sweep.py")
    with pytest.warns(UserWarning, match="other code.*job function"):
        result = run_sweep(changed, changed.scale("quick"), tmp_path / "out", progress=False)
    assert result.ran == 8


def test_code_fingerprint_reads_code_as_text_without_prose():
    # The exact form is pinned: it is what records are stamped with, so it must not depend on
    # the Python version (ast.dump's does) and must drop exactly the prose.
    source = (
        '"""Module doc."""\n'
        'import os  # why é\n'
        '\n'
        'def f(x):\n'
        '    """Doc\n'
        '    on two lines."""  # trailing remark\n'
        '    s = "# in a string, kept"\n'
        '    return (x,  # a comment inside an expression\n'
        '            "é")   \n'
        'class A:\n'
        '    "one-line doc"\n'
        '    async def g(self):\n'
        '        """nested doc"""; return 1\n'
    ).encode()
    assert code_text(source, "t.py") == (
        b'import os\n'
        b'def f(x):\n'
        b'    s = "# in a string, kept"\n'
        b'    return (x,\n'
        b'            "\xc3\xa9")\n'
        b'class A:\n'
        b'    async def g(self):\n'
        b'        ; return 1'
    )
    # Blank lines and trailing spaces inside a multi-line literal are data, not layout.
    assert code_text(b's = """a\n\n   b   \n"""\n', "t.py") == b's = """a\n\n   b   \n"""'
    assert code_text(b's = """a\n   b\n"""\n', "t.py") == b's = """a\n   b\n"""'
    # Line ends, a BOM and the file's encoding do not matter; offsets are right past non-ASCII text.
    lf = code_text(b'x = "\xc3\xa9"  # c\ndef f():\n    """d"""\n    return 2\n', "t.py")
    assert lf == b'x = "\xc3\xa9"\ndef f():\n    return 2'
    assert code_text(b'x = "\xc3\xa9"  # c\r\ndef f():\r\n    """d"""\r\n    return 2\r\n', "t.py") == lf
    assert code_text(b'\xef\xbb\xbfx = "\xc3\xa9"  # c\ndef f():\n    """d"""\n    return 2\n', "t.py") == lf
    latin1 = b'# -*- coding: latin-1 -*-\nx = "\xe9"  # c\ndef f():\n    """d"""\n    return 2\n'
    assert code_text(latin1, "t.py") == lf


def _fake_records(experiment, finals: dict[str, list[float]]):
    return Records(experiment, [
        {"condition": c, "seed": s, "status": "ok", "metrics": {"final": v}, "curves": {"value": [v]}}
        for c, values in finals.items() for s, v in enumerate(values)
    ])


def test_claims_are_computed_from_the_records(toy_experiments):
    experiment = get_experiment("toy-sweep")
    (claim,) = experiment.claims
    holds = claim.evaluate(_fake_records(experiment, {"flat": [0.0, 1.0], "up": [5.0, 6.0]}))
    fails = claim.evaluate(_fake_records(experiment, {"flat": [5.0, 6.0], "up": [0.0, 1.0]}))
    assert (holds["verdict"], holds["holds"]) == ("holds", True) and (fails["verdict"], fails["holds"]) == ("fails", False)
    assert fails["measured"] == {"up": 0.5, "flat": 5.5}
    assert fails["decision"]["interval"][1] < 0 and "Welch" in fails["decision"]["test"]
    # Means apart by less than their spread: the data cannot decide, whichever mean is higher.
    close = claim.evaluate(_fake_records(experiment, {"flat": [0.0, 3.0], "up": [1.0, 4.0]}))
    assert (close["verdict"], close["holds"]) == ("undecided", None)
    missing = claim.evaluate(_fake_records(experiment, {"flat": [1.0]}))  # 'up' never ran
    assert missing["verdict"] == "undecided" and "no successful runs" in missing["error"]


def test_cartpole_noise_claims_fail_on_records_that_contradict_them():
    experiment = get_experiment("cartpole-noise")
    rows = []
    for c in experiment.conditions:
        scale = c.params["noise_scale"]
        # Cost linear (not quadratic) in noise, drops at low noise, none at high noise.
        # 20 runs of 4 trials: half of them dropped at low noise, none at high noise.
        rows += [{"condition": c.name, "seed": s, "status": "ok",
                  "curves": {"balance_seconds": [5.0, 60.0, 5.0, 60.0] if scale <= 4 else [60.0] * 4},
                  "metrics": {"balanced_fraction": 0.5 if scale <= 4 else 1.0,
                              "steady_cost": 0.01 * (scale + 1) * (1 + 0.01 * s), "balance_seconds": 5.0}}
                 for s in range(20)]
    results = {cl.id: cl.evaluate(Records(experiment, rows)) for cl in experiment.claims}
    assert not any("error" in r for r in results.values()), results
    assert results["expert_balances_at_moderate_noise"]["verdict"] == "fails", results
    assert results["steady_cost_quadratic_in_noise"]["verdict"] == "fails", results
    # No drop at 32x cannot show the drop rate is 0 (it stays open); one drop shows the robustness is finite.
    assert results["noise_eventually_defeats_expert"]["verdict"] == "undecided", results
    rows[-1]["metrics"]["balanced_fraction"] = 0.75
    assert experiment.claims[2].evaluate(Records(experiment, rows))["verdict"] == "holds"
    assert results["steady_cost_quadratic_in_noise"]["measured"]["slope"] < 1.5


def test_the_report_counts_the_three_verdicts_apart_and_shows_what_decided_each():
    def entry(verdict, **decision):
        return {"id": verdict, "verdict": verdict, "holds": {"holds": True, "fails": False}.get(verdict),
                "decision": {"test": "Barnard's exact test, 9/10 vs 10/10", "statistic": -0.1, "p_value": None,
                             "interval": None, "level": 0.05, **decision}}

    claims = [entry("holds", p_value=0.0123), entry("fails", interval=[-0.4, -0.1]), entry("undecided", p_value=0.5),
              {"id": "broken", "verdict": "undecided", "holds": None, "decision": None, "error": "ValueError: no runs"}]
    assert claims_cell(claims) == "1 / 1 / 2 of 4"
    assert decision_cell(claims[0]) == ("Barnard's exact test, 9/10 vs 10/10; statistic -0.1; p = 0.0123; level 0.05")
    assert decision_cell(claims[1]).endswith("interval [-0.4, -0.1]; level 0.05")
    assert decision_cell(claims[3]) == "not computable: ValueError: no runs"


def test_a_quick_run_writes_every_claims_verdict_and_test_into_metrics_and_report(tmp_path, toy_experiments):
    path, ok = reproduce(quick=True, out_dir=tmp_path, progress=False, names=["toy-sweep"])
    (claim,) = json.loads((tmp_path / "toy-sweep" / "metrics.json").read_text())["claims"]
    assert ok and claim["verdict"] in ("holds", "fails", "undecided") and "Welch" in claim["decision"]["test"]
    assert claim["holds"] == {"holds": True, "fails": False, "undecided": None}[claim["verdict"]]
    report = path.read_text()
    assert "| claims: holds / fails / undecided |" in report and claims_cell([claim]) in report
    row = next(line for line in report.splitlines() if "`up_beats_flat`" in line)
    assert {"holds": "✓ holds", "fails": "✗ fails", "undecided": "? undecided"}[claim["verdict"]] in row
    assert decision_cell(claim).replace("|", "\\|") in row


def test_reproduce_quick_writes_a_report_whose_figures_exist(tmp_path):
    path, ok = reproduce(quick=True, out_dir=tmp_path, progress=False, names=["cartpole-noise"])  # the report, not the runs
    assert ok
    report = path.read_text()
    assert report.startswith("# lfd-lab report") and "| experiment |" in report
    assert "cartpole-noise" in report and "lab run cartpole-noise --quick" in report
    images = [line[line.index("(") + 1 : -1] for line in report.splitlines() if line.startswith("![")]
    assert images and all((tmp_path / image).is_file() for image in images)
    metrics = json.loads((tmp_path / "cartpole-noise" / "metrics.json").read_text())
    assert {"lab", "mujoco", "numpy", "python"} <= set(metrics["versions"])
    assert all(c["verdict"] in ("holds", "fails", "undecided") and c["decision"]["test"] for c in metrics["claims"])
    cond = metrics["metrics"]["noise_x1"]["steady_cost"]
    assert cond["ci_low"] <= cond["mean"] <= cond["ci_high"] and cond["n"] == 3


def test_experiment_module_runs_as_a_script(tmp_path):
    result = subprocess.run([sys.executable, str(ROOT / "experiments" / "cartpole_noise.py"), "--quick", "--out",
                             str(tmp_path), "--no-progress"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "cartpole-noise" / "curves.csv").is_file()
    assert "claims (holds / fails / undecided)" in result.stdout


def test_golden_compare_names_what_moved(tmp_path):
    from lab.harness.experiment import GoldenTolerance

    header = "condition,seed,trial,metric,value\n"
    (tmp_path / "g.csv").write_text(header + "a,0,0,m,1.0\na,0,1,m,2.0\nb,1,0,m,3.0\n")
    (tmp_path / "n.csv").write_text(header + "a,0,0,m,1.0\na,0,1,m,2.5\nc,0,0,m,1.0\n")
    problems = compare(tmp_path / "n.csv", tmp_path / "g.csv", GoldenTolerance(atol=0.1, why="test"))
    assert any("condition=a, seed=0, trial=1, metric=m: golden 2.0, now 2.5" in p for p in problems)
    assert any("condition=b, seed=1, trial=0" in p and "missing" in p for p in problems)
    assert any("condition=c" in p and "new value" in p for p in problems)
    assert len(problems) == 3
    assert compare(tmp_path / "g.csv", tmp_path / "g.csv", GoldenTolerance()) == []


def test_golden_check_exact_refuses_a_one_ulp_move_that_the_tolerance_lets_pass(tmp_path):
    from lab.harness.experiment import GoldenTolerance
    from lab.harness.golden import EXACT

    header = "condition,seed,trial,metric,value\n"
    (tmp_path / "g.csv").write_text(header + "a,0,0,m,1.0\n")
    (tmp_path / "n.csv").write_text(header + f"a,0,0,m,{float(np.nextafter(1.0, 2.0))!r}\n")
    assert compare(tmp_path / "n.csv", tmp_path / "g.csv", GoldenTolerance(rtol=1e-9, why="test")) == []
    assert [p.split(":")[0] for p in compare(tmp_path / "n.csv", tmp_path / "g.csv", EXACT)] == [
        "condition=a, seed=0, trial=0, metric=m"]


def test_mean_ci_is_a_student_t_interval():
    ci = mean_ci([1.0, 2.0, 3.0])
    assert ci["mean"] == 2.0 and ci["ci_high"] - 2.0 == pytest.approx(4.302653 / np.sqrt(3), rel=1e-6)
    assert np.isnan(mean_ci([1.0])["ci_low"])


@pytest.mark.parametrize("successes", [0, 1, 5, 9, 10])
def test_proportion_ci_inverts_the_score_test_and_stays_inside_zero_one(successes):
    """The Wilson bounds are where the score statistic (p_hat - p)^2 / (p (1 - p) / n) equals
    z^2 (an independent characterisation); a t interval of 0/1 values would cross 0 at 1 of 10
    and have zero width at 0 of 10."""
    n, z = 10, 1.959963985
    ci = proportion_ci(successes, n)
    assert ci["mean"] == successes / n and (ci["successes"], ci["trials"]) == (successes, n)
    assert 0.0 <= ci["ci_low"] <= ci["mean"] <= ci["ci_high"] <= 1.0 and ci["ci_high"] - ci["ci_low"] > 0.1
    for bound in (ci["ci_low"], ci["ci_high"]):
        if 0.0 < bound < 1.0:
            assert (successes / n - bound) ** 2 == pytest.approx(z * z * bound * (1 - bound) / n, rel=1e-6)
    assert (ci["ci_low"] == 0.0) == (successes == 0) and (ci["ci_high"] == 1.0) == (successes == n)
    with pytest.raises(ValueError, match="11 of 10"):
        proportion_ci(11, 10)


def test_an_indicator_metric_is_summarised_as_a_rate_inside_zero_one():
    """Issue 37: the per-condition summary gave the moth's 'collided' (2 of 10 runs) the t
    interval [-0.10, 0.50]; a 0/1 metric now gets the Wilson interval, any other the t interval."""
    from lab.harness import Condition, Experiment, Records, Scale
    from lab.harness.aggregate import summarise

    experiment = Experiment(name="rates", figure="", description="", conditions=(Condition("a", {}),),
                            scales={"quick": Scale("quick", 10, {}), "full": Scale("full", 10, {})},
                            run=lambda c, s, sc: {})
    records = Records(experiment, [{"condition": "a", "seed": k, "status": "ok", "curves": {},
                                    "metrics": {"collided": float(k < 2), "time": float(k < 2)+ 0.5}}
                                   for k in range(10)])
    block = summarise(records)["a"]
    assert block["collided"]["mean"] == 0.2 and (block["collided"]["successes"], block["collided"]["trials"]) == (2, 10)
    assert block["collided"] == {**block["collided"], **proportion_ci(2, 10)} and block["collided"]["ci_low"] > 0
    assert block["time"]["ci_low"] == mean_ci([1.5] * 2 + [0.5] * 8)["ci_low"]  # not 0/1: the t interval


def test_median_ci_is_an_order_statistic_interval_that_counts_not_reached_as_largest():
    ci = median_ci(np.arange(1.0, 11.0))  # n = 10: [x_(2), x_(9)], coverage 1 - 2 P(B <= 1) = 0.979
    assert ci["median"] == 5.5 and (ci["median_ci_low"], ci["median_ci_high"]) == (2.0, 9.0)
    assert ci["coverage"] == pytest.approx(1 - 2 * 11 / 1024) and (ci["finite"], ci["infinite"]) == (10, 0)
    censored = median_ci([3.0, 4.0, np.inf, np.inf, np.inf, np.nan])  # NaN dropped; n = 5 < 6: [min, max]
    assert censored["median"] == np.inf and censored["median_ci_low"] == 3.0 and censored["median_ci_high"] == np.inf
    assert (censored["finite"], censored["infinite"]) == (2, 3) and censored["coverage"] == pytest.approx(1 - 2 / 32)
    assert np.isnan(median_ci([])["median"])


def test_side_by_side_interleaves_and_reports_ratios():
    calls = []
    timing = side_by_side({"a": lambda: calls.append("a"), "b": lambda: calls.append("b")}, repeats=3, warmup=0)
    assert calls == ["a", "b"] * 3
    assert timing["ratio_to_a"]["a"] == 1.0 and timing["ratio_to_a"]["b"] > 0


def test_bench_quick_writes_metrics(tmp_path):
    result = _lab("bench", "--quick", "--out", str(tmp_path), "sim-wrappers")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "bench" / "metrics.json").read_text())
    ratio = metrics["benchmarks"]["sim-wrappers"]["measurements"]["ratio_to_bare"]["noisy"]
    assert ratio > 0


def test_claims_are_undecided_when_a_job_failed(toy_experiments):
    experiment = get_experiment("toy-sweep")
    (claim,) = experiment.claims
    rows = [{"condition": c, "seed": s, "status": "ok", "metrics": {"final": v}, "curves": {"value": [v]}}
            for c, v in (("flat", 0.0), ("up", 5.0)) for s in range(2)]
    rows.append({"condition": "up", "seed": 2, "status": "failed", "error": "boom"})
    result = claim.evaluate(Records(experiment, rows))
    assert result["verdict"] == "undecided" and result["holds"] is None and "incomplete" in result["error"]


def test_cartpole_lqr_claims_fail_on_records_that_contradict_them():
    experiment = get_experiment("cartpole-lqr")
    bad = {"dropped": 1.0, "pole_fell": 1.0, "pi_steps_to_5pct": float("nan"), "seconds_to_5pct": float("nan"),
           "final_gain_error": 0.5, "min_gain_error": 0.3, "offline_gain_error": 0.2, "offline_iterations": 10.0,
           "initial_closed_loop_radius": 0.9, "seconds_balanced": 150.0}
    rows = [{"condition": c.name, "seed": s, "status": "ok",
             "metrics": bad | ({"dropped": 0.0, "pole_fell": 0.0} if c.name == "q_from_unstable" else {})}
            for c in experiment.conditions for s in range(3)]
    results = {cl.id: cl.evaluate(Records(experiment, rows)) for cl in experiment.claims}
    assert not any("error" in r for r in results.values()), results
    verdicts = {k: r["verdict"] for k, r in results.items()}
    # Every one-shot share is 0 of 3 (shown below 0.9); the unstable start is not (radius 0.9), so its claim
    # is untested, not false.
    assert verdicts == {**dict.fromkeys(verdicts, "fails"), "q_needs_stabilising_policy": "undecided"}, verdicts
    # A learner that touches 5 % but drifts away again has not learned.
    drifted = bad | {"dropped": 0.0, "pi_steps_to_5pct": 3.0, "seconds_to_5pct": 30.0, "final_gain_error": 0.2}
    rows = [{"condition": c.name, "seed": s, "status": "ok", "metrics": drifted}
            for c in experiment.conditions for s in range(3)]
    assert experiment.claims[0].evaluate(Records(experiment, rows))["holds"] is False


def _swingup_records(experiment, metrics_by_condition, seeds=10):
    """The claims' verdicts on records of the conditions given (the claims read 001's conditions
    only; the ``_one_fit`` twins are reported beside them)."""
    rows = [{"condition": c.name, "seed": s, "status": "ok", "metrics": metrics_by_condition[c.name](s)}
            for c in experiment.conditions if c.name in metrics_by_condition for s in range(seeds)]
    return {cl.id: cl.evaluate(Records(experiment, rows))["verdict"] for cl in experiment.claims}


def test_swingup_claims_follow_the_records():
    ctd = get_experiment("swingup-ctd")

    def run(trials, early):
        return lambda s: {"trials_to_45s": float(trials + s % 3), "early_time_up": early + s, "final_time_up": 50.0}

    # 001's story: the model does not help, the actor helps early and finishes with scratch (within 5 trials).
    paper = {"scratch": run(20, 5.0), "primed_actor": run(21, 30.0), "primed_model": run(20, 5.0),
             "primed_actor_model": run(21, 30.0)}
    assert _swingup_records(ctd, paper) == {"ctd_primed_model_no_speedup": "holds", "ctd_primed_actor_early_boost": "holds",
                                            "ctd_primed_actor_same_finish": "holds"}
    # The opposite: a primed model saves 12 trials, the actor finishes 20 later and its 1 s lower start is
    # inside the runs' spread (undecided, not shown either way).
    opposite = {"scratch": run(20, 5.0), "primed_actor": run(40, 4.0), "primed_model": run(8, 5.0),
                "primed_actor_model": run(8, 5.0)}
    assert _swingup_records(ctd, opposite) == {"ctd_primed_model_no_speedup": "fails",
                                               "ctd_primed_actor_early_boost": "undecided",
                                               "ctd_primed_actor_same_finish": "fails"}
    # Scratch never reaching 45 s while the primed conditions do: priming is shown to help, both claims fail.
    never = {**paper, "scratch": lambda s: {"trials_to_45s": np.inf, "early_time_up": 5.0 + s, "final_time_up": 20.0}}
    results = _swingup_records(ctd, never)
    assert results["ctd_primed_model_no_speedup"] == results["ctd_primed_actor_same_finish"] == "fails"
    # Neither reaching it: whether they differ is unknown, and both are undecided.
    nobody = {name: never["scratch"] for name in paper}
    results = _swingup_records(ctd, nobody)
    assert results["ctd_primed_model_no_speedup"] == results["ctd_primed_actor_same_finish"] == "undecided"

    dyna = get_experiment("swingup-dyna")
    fast = {"scratch": run(6, 5.0), "primed_model": run(1, 5.0), "ctd_scratch": run(20, 5.0)}
    assert set(_swingup_records(dyna, fast).values()) == {"holds"}
    slow = {"scratch": lambda s: {"trials_to_45s": np.inf, "early_time_up": 5.0, "final_time_up": 5.0},
            "primed_model": run(6, 5.0), "ctd_scratch": run(20, 5.0)}
    assert set(_swingup_records(dyna, slow).values()) == {"fails"}


def test_spot_check_recomputes_stored_records_and_names_a_one_ulp_difference(tmp_path, toy_experiments):
    from lab.harness.verify import spot_check

    experiment = get_experiment("toy-sweep")
    run_sweep(experiment, experiment.scale("quick"), tmp_path, progress=False)
    store = RunStore(tmp_path / "toy-sweep")
    before = {p: p.read_bytes() for p in store.runs.rglob("*.json")}
    record = store.read("up", 1)
    record["curves"]["value"][2] = float(np.nextafter(record["curves"]["value"][2], np.inf))  # one ulp
    store.write(record)
    checks = {(c.condition, c.seed): c for c in spot_check(experiment, tmp_path, seeds=(0, 1))}
    assert set(checks) == {("flat", 0), ("flat", 1), ("up", 0), ("up", 1)}
    for key, check in checks.items():  # recomputed in this process, like the sweep (same pid)
        assert [d.split(":")[0] for d in check.differences] == (["curves.value[2]"] if key == ("up", 1) else [])
        assert check.identical == (key != ("up", 1))
    after = {p: p.read_bytes() for p in store.runs.rglob("*.json")}
    assert set(after) == set(before)  # nothing written: only the tampered record differs, by our hand
    assert [p for p in before if before[p] != after[p]] == [store.path("up", 1)]


def test_an_experiments_settings_join_every_scale_and_unknown_ones_are_refused():
    from lab.harness import Condition, Experiment, Scale

    experiment = Experiment(name="with-settings", figure="", description="", conditions=(Condition("a", {}),),
                            scales={"quick": Scale("quick", 1, {"n": 1}), "full": Scale("full", 2, {"n": 5})},
                            run=lambda c, s, sc: {}, settings={"vision": "fast"})
    default, changed = experiment.scale("full"), experiment.scale("full", settings={"vision": "rendered"})
    assert default.vision == "fast" and default.n == 5 and default.seeds == 2
    assert changed.vision == "rendered" and changed.fingerprint() != default.fingerprint()
    with pytest.raises(ValueError, match="no setting 'colour'"):
        experiment.scale("quick", settings={"colour": "red"})


def test_a_setting_the_experiment_cannot_run_with_is_refused_before_any_work(tmp_path, capsys):
    """Was: ``lab run arm-pole --quick --set vision=bogus`` ran all 7 jobs, each failing, wrote
    failed records, metrics and a figure, and then refused every other value for that folder."""
    from lab.harness.runner import add_run_arguments, cli_run

    parser = argparse.ArgumentParser()
    add_run_arguments(parser)
    with pytest.raises(SystemExit, match=r"cannot run with vision='bogus': ArmPoleConfig.vision must be one of"):
        cli_run("arm-pole", parser.parse_args(["--quick", "--set", "vision=bogus", "--out", str(tmp_path / "R")]))
    assert not (tmp_path / "R").exists()


def test_a_scale_mismatch_names_the_differing_setting_and_the_way_forward(tmp_path):
    from lab.harness import Condition, Experiment, Scale

    experiment = Experiment(name="with-settings", figure="", description="", conditions=(Condition("a", {}),),
                            scales={"quick": Scale("quick", 1, {"n": 1}), "full": Scale("full", 2, {"n": 5})},
                            run=lambda c, s, sc: {"curves": {}, "metrics": {"v": 1.0}}, settings={"vision": "fast"})
    run_sweep(experiment, experiment.scale("quick", settings={"vision": "rendered"}), tmp_path, progress=False)
    with pytest.raises(ScaleMismatchError, match=r"vision: recorded 'rendered', now 'fast'.*Run with those settings "
                                                 r"again, use another --out, or --force"):
        run_sweep(experiment, experiment.scale("quick"), tmp_path, progress=False)


def test_records_are_the_same_whatever_the_blas_threads_and_jobs(tmp_path):
    """The lab pins one BLAS thread in every process that computes a job (lab/harness/blas.py):
    without it, the slotcar's HSE-PSR and DAgger numbers moved with OPENBLAS_NUM_THREADS and
    between --jobs 1 and the joblib workers."""
    records = {}
    for threads, jobs in (("unset", 1), ("1", 1), ("2", 1), ("unset", 2)):
        env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
        if threads != "unset":
            env.update(OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads)
        out = tmp_path / f"{threads}-{jobs}"
        done = subprocess.run([sys.executable, "-m", "lab.cli", "run", "slotcar", "--quick", "--seeds", "1",
                               "--jobs", str(jobs), "--out", str(out), "--no-progress"],
                              capture_output=True, text=True, env=env)
        assert done.returncode == 0, done.stderr[-2000:]
        record = json.loads((out / "slotcar" / "runs" / "demonstration" / "0.json").read_text())
        records[(threads, jobs)] = {key: record[key] for key in ("curves", "metrics", "arrays")}
    reference = records[("1", 1)]
    assert len(reference["metrics"]) > 20
    for key, record in records.items():
        assert record == reference, f"OPENBLAS_NUM_THREADS={key[0]}, --jobs {key[1]}"
