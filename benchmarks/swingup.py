"""Swing-up learning cost: one real CTD trial (MuJoCo pendulum + agent) against one DYNA mental
trial (the agent in its learned model), side by side, and from them the CPU time of the
swing-up experiments' full scales."""

from __future__ import annotations

import copy

import numpy as np

import lab
from lab.harness import get_experiment
from lab.harness.bench import benchmark, side_by_side
from lab.learners.ctd.dyna import learning_run, mental_trial
from lab.rollout import rollout
from lab_experiments._swingup import swingup_agent


@benchmark("swingup-trial", "CTD swing-up: a real 60 s trial vs a DYNA mental trial; full-scale CPU time of "
                            "swingup-ctd and swingup-dyna")
def swingup_trial(quick: bool) -> dict:
    seconds = 10.0 if quick else 60.0
    steps = int(round(seconds * 60))
    env = lab.make("pendulum", max_episode_steps=steps)
    # A few learning trials first, so the agent has the fields a learning run works with.
    warm = swingup_agent(seed=0, prime_model=True)
    learning_run(env, warm, trials=1 if quick else 3, steps=steps, mental_trials=0, seed=0)

    def real():  # as a learning run does it: the trial, then the critic's end-of-trial fit
        agent = copy.deepcopy(warm)
        rollout(env, agent, steps=steps, seed=1)
        agent.end_trial()

    def mental():
        mental_trial(copy.deepcopy(warm), steps, np.random.default_rng(1))

    timing = side_by_side({"real_trial": real, "mental_trial": mental}, repeats=2 if quick else 3)
    per_second = {k: v / seconds for k, v in timing["median_s"].items()}
    timing["agent_fields"] = {"critic": warm.critic.rfwr_.n_fields, "model": warm.model.rfwr_.n_fields,
                              "actor": warm.actor.rfwr_.n_fields}
    timing["cpu_s_per_simulated_s"] = per_second
    estimates = {}
    for name in ("swingup-ctd", "swingup-dyna"):
        experiment = get_experiment(name)
        full = experiment.scale("full")
        cpu = 0.0
        for condition in experiment.conditions:
            mental_per_real = condition.params.get("mental_trials", 0)
            per_trial = full.trial_seconds * (per_second["real_trial"] + mental_per_real * per_second["mental_trial"])
            cpu += full.seeds * full.trials * per_trial
        estimates[name] = {"cpu_hours": cpu / 3600.0, "wall_hours_on_2_workers": cpu / 7200.0,
                           "seeds": full.seeds, "trials": full.trials}
    timing["full_scale_estimate"] = estimates
    timing["note"] = ("estimate at the benchmark agent's field count; a learning run grows fields, so later "
                      "trials cost more (the sweep's job_time_s in metrics.json is the measured total)")
    return timing
