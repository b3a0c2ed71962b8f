"""Swing-up learning cost: one real 60 s CTD trial (MuJoCo pendulum + agent, then the critic's
end-of-trial fit) against the same trial run by the lab's code as it was before the performance
work (commit ``BASELINE_COMMIT``, exported from git into a temporary folder and run in a
subprocess, interleaved with this code's trials: ``ctd_trial_speedup``), against this code with
the NumPy RFWR engine instead of the compiled one (``ctd_trial_speedup_engine_only``); a DYNA
mental trial, compiled and by the Python agent step (``ctd_mental_trial_speedup_compiled``), and
a real trial with Doya's RBF critic (the ablation's), compiled and by the Python step
(``ctd_rbf_trial_speedup_compiled``), and this code's trial in rollout's Python loop instead of
the native rollout (``ctd_native_rollout_speedup``); from them the CPU time of the swing-up
experiments' full scales. Every candidate times itself (its agent's copy left out). Without a git checkout (an
installed wheel) the baseline is skipped and said so."""

from __future__ import annotations

import contextlib
import copy
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time

import numpy as np

import lab
import lab.rollout
from lab.harness import get_experiment
from lab.harness.bench import benchmark, headline_entry, repeats_for, side_by_side
from lab.learners.ctd.dyna import learning_run, mental_trial
from lab.resources import repository_root
from lab.rollout import rollout
from lab_experiments._swingup import swingup_agent

BASELINE_COMMIT = "0ac19b1"  # main before the performance issue (13): NumPy RFWR engine, old env layer

# Run by the baseline's own Python in its exported tree: the same warm-up and trial as below,
# one timed trial per line read from stdin, its time written back.
_BASELINE_SERVER = """
import json, sys, copy, time
import lab, lab.harness
from lab.learners.ctd.dyna import learning_run
from lab.rollout import rollout
from lab_experiments._swingup import swingup_agent
steps, warm_trials, prime_model = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "1"
env = lab.make("pendulum", max_episode_steps=steps)
warm = swingup_agent(seed=0, prime_model=prime_model)
learning_run(env, warm, trials=warm_trials, steps=steps, mental_trials=0, seed=0)
print(json.dumps({"fields": [warm.critic.rfwr_.n_fields, warm.model.rfwr_.n_fields, warm.actor.rfwr_.n_fields]}),
      flush=True)
for line in sys.stdin:
    agent = copy.deepcopy(warm)
    start = time.perf_counter()
    rollout(env, agent, steps=steps, seed=1)
    agent.end_trial()
    print(json.dumps({"trial_s": time.perf_counter() - start}), flush=True)
"""


class _Baseline:
    """The baseline commit's trial in a subprocess: ``trial()`` runs one and returns its time."""

    def __init__(self, steps: int, warm_trials: int, prime_model: bool) -> None:
        root = repository_root()
        if root is None or not (root / ".git").exists():
            raise RuntimeError("no git checkout to export the baseline commit from")
        self._dir = tempfile.TemporaryDirectory(prefix="lab-baseline-")
        archive = subprocess.run(["git", "-C", str(root), "archive", BASELINE_COMMIT], check=True,
                                 capture_output=True).stdout
        with tarfile.open(fileobj=__import__("io").BytesIO(archive)) as tar:
            tar.extractall(self._dir.name, filter="data")
        env = {**os.environ, "PYTHONPATH": self._dir.name}
        self._proc = subprocess.Popen([sys.executable, "-c", _BASELINE_SERVER, str(steps), str(warm_trials),
                                       "1" if prime_model else "0"],
                                      cwd=self._dir.name, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      text=True)
        self.fields = json.loads(self._proc.stdout.readline())["fields"]

    def trial(self) -> float:
        self._proc.stdin.write("go\n")
        self._proc.stdin.flush()
        return json.loads(self._proc.stdout.readline())["trial_s"]

    def close(self) -> None:
        self._proc.stdin.close()
        self._proc.wait(timeout=60)
        self._dir.cleanup()


@contextlib.contextmanager
def _native_rollouts(allowed: bool):
    """Within the block, rollouts take the native path where it applies (``allowed``) or the
    Python loop always (the native path's share of the speed-up)."""
    if allowed:
        yield
        return
    with lab.rollout.python_loop_only():
        yield


def _with_engine(agent, engine: str):
    """A copy of ``agent`` whose RFWR critic, model and actor (those it has) use ``engine``."""
    agent = copy.deepcopy(agent)
    for part in (agent.critic, agent.model, agent.actor):
        if hasattr(part, "rfwr_"):  # Doya's RBF critic has no RFWR
            part.rfwr_.engine = engine
    return agent


@benchmark("swingup-trial", "CTD swing-up: a real 60 s trial with the compiled RFWR engine vs the NumPy engine, a DYNA "
                            "mental trial; full-scale CPU time of the swing-up experiments")
def swingup_trial(quick: bool) -> dict:
    seconds = 10.0 if quick else 60.0
    steps = int(round(seconds * 60))
    env = lab.make("pendulum", max_episode_steps=steps)
    # A few learning trials first, so the agent has the fields a learning run works with; the
    # model primed from the teacher's demonstrations at full size (quick skips the ~10 s plan).
    prime_model = not quick
    warm = swingup_agent(seed=0, prime_model=prime_model)
    learning_run(env, warm, trials=1 if quick else 3, steps=steps, mental_trials=0, seed=0)

    rbf_warm = swingup_agent(seed=0, critic="rbf")  # the ablation's RBF critic (Doya's)
    learning_run(env, rbf_warm, trials=1 if quick else 3, steps=steps, mental_trials=0, seed=0)

    def timed(fn):
        start = time.perf_counter()
        fn()
        return time.perf_counter() - start

    def real(warm_agent, engine: str = "compiled", compiled_step: bool = True, native: bool = True):
        def go():  # as a learning run does it: the trial, then the critic's end-of-trial fit
            agent = _with_engine(warm_agent, engine)
            agent.use_compiled_step = compiled_step

            def trial():
                with _native_rollouts(native):
                    rollout(env, agent, steps=steps, seed=1)
                agent.end_trial()
            return timed(trial)
        return go

    def mental(compiled_step: bool):
        def go():
            agent = copy.deepcopy(warm)
            agent.use_compiled_step = compiled_step
            return timed(lambda: mental_trial(agent, steps, np.random.default_rng(1)))
        return go

    try:
        baseline: _Baseline | None = _Baseline(steps, 1 if quick else 3, prime_model)
    except (RuntimeError, subprocess.CalledProcessError, OSError) as error:
        baseline, baseline_error = None, f"{type(error).__name__}: {error}"

    candidates = {"real_trial": real(warm), "real_trial_numpy_engine": real(warm, "vectorized"),
                  "mental_trial": mental(True), "mental_trial_python_step": mental(False),
                  "rbf_real_trial": real(rbf_warm), "rbf_real_trial_python_step": real(rbf_warm, compiled_step=False),
                  "real_trial_python_loop": real(warm, native=False)}
    if baseline is not None:
        candidates["real_trial_baseline_commit"] = baseline.trial  # the subprocess times its own trial
    try:
        timing = side_by_side(candidates, repeats=repeats_for(quick, full=5, quick_repeats=2), self_timed=True)
    finally:
        if baseline is not None:
            baseline.close()
    times = timing["times_s"]

    def speedups(fast: str, slow: str) -> list[float]:  # paired within each round
        return [b / a for a, b in zip(times[fast], times[slow])]

    per_second = {k: v / seconds for k, v in timing["median_s"].items()}
    timing["agent_fields"] = {"critic": warm.critic.rfwr_.n_fields, "model": warm.model.rfwr_.n_fields,
                              "actor": warm.actor.rfwr_.n_fields}
    timing["cpu_s_per_simulated_s"] = per_second
    timing["full_scale_estimate"] = _full_scale_estimate(per_second)
    timing["note"] = ("estimate at the benchmark agent's field count; a learning run grows fields, so later "
                      "trials cost more (the sweep's job_time_s in metrics.json is the measured total)")
    headline = _trial_headline(speedups, times, seconds)
    if baseline is not None:
        timing["baseline"] = {"commit": BASELINE_COMMIT, "agent_fields": baseline.fields}
        headline["ctd_trial_speedup"] = headline_entry(
            speedups("real_trial", "real_trial_baseline_commit"), target=">= 10", unit="ratio",
            note=f"a real {seconds:.0f} s trial + end-of-trial fit, the code at {BASELINE_COMMIT} (before this "
                 f"work) over this code, interleaved; each trial timed in its own process without imports")
    else:
        timing["baseline"] = {"commit": BASELINE_COMMIT, "skipped": baseline_error}
    timing["headline"] = headline
    return timing


def _full_scale_estimate(per_second: dict) -> dict:
    """The swing-up experiments' full-scale CPU time at the measured cost per simulated second."""
    estimates = {}
    for name in ("swingup-ctd", "swingup-dyna", "swingup-ablation", "swingup-rbf-learner"):
        experiment = get_experiment(name)
        full = experiment.scale("full")
        cpu = 0.0
        for condition in experiment.conditions:
            mental_per_real = condition.params.get("mental_trials", 0)
            per_trial = full.trial_seconds * (per_second["real_trial"] + mental_per_real * per_second["mental_trial"])
            cpu += full.seeds * full.trials * per_trial
        estimates[name] = {"cpu_hours": cpu / 3600.0, "wall_hours_on_2_workers": cpu / 7200.0,
                           "seeds": full.seeds, "trials": full.trials}
    return estimates


def _trial_headline(speedups, times: dict, seconds: float) -> dict:
    """The benchmark's headline ratios and times (``speedups(fast, slow)``: paired per round)."""
    headline = {
        "ctd_trial_speedup_engine_only": headline_entry(
            speedups("real_trial", "real_trial_numpy_engine"), target=None, unit="ratio",
            note=f"a real {seconds:.0f} s trial + end-of-trial fit, this code with the NumPy RFWR engine over the "
                 "compiled one (same agent, seed and env: the engine's share of the speed-up)"),
        "ctd_native_rollout_speedup": headline_entry(
            speedups("real_trial", "real_trial_python_loop"), target=None, unit="ratio",
            note=f"a real {seconds:.0f} s trial + end-of-trial fit, the compiled agent step in rollout's Python loop "
                 "(env.step through the Gymnasium API) over the native rollout (one compiled call for the trial, "
                 "lab.sim.native; the same numbers, tests/test_native_rollout.py)"),
        "ctd_real_trial_s": headline_entry(times["real_trial"], target=None, unit="s",
                                           note=f"one real {seconds:.0f} s trial + end-of-trial fit"),
        "ctd_mental_trial_s": headline_entry(times["mental_trial"], target=None, unit="s",
                                             note=f"one DYNA mental trial of {seconds:.0f} s"),
        "ctd_mental_trial_speedup_compiled": headline_entry(
            speedups("mental_trial", "mental_trial_python_step"), target=None, unit="ratio",
            note=f"a DYNA mental trial of {seconds:.0f} s (+ end-of-trial fit), the Python agent step and loop over "
                 "the compiled mental trial (the same numbers, tests/test_ctd.py)"),
        "ctd_rbf_trial_speedup_compiled": headline_entry(
            speedups("rbf_real_trial", "rbf_real_trial_python_step"), target=None, unit="ratio",
            note=f"a real {seconds:.0f} s trial with Doya's RBF critic (the ablation's), the Python agent step over "
                 "the compiled one"),
    }
    return headline
