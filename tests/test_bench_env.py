"""The env-layer benchmarks (benchmarks/env.py) run at a tiny size and return their named
headline fields; no timing is asserted."""

from __future__ import annotations

import math

import pytest

import lab
from lab.harness.bench import list_benchmarks


def _run(name: str) -> dict:
    benchmarks = {b.name: b for b in list_benchmarks()}
    assert name in benchmarks, sorted(benchmarks)
    return benchmarks[name].run(True)


def _check_headline(headline: dict, expected: list[str]) -> None:
    missing = sorted(set(expected) - set(headline))
    assert not missing, f"missing headline metrics {missing}; got {sorted(headline)}"
    for name, entry in headline.items():
        for key in ("value", "min", "max"):
            assert isinstance(entry[key], float) and math.isfinite(entry[key]) and entry[key] > 0, (name, key, entry)
        assert entry["min"] <= entry["value"] <= entry["max"], (name, entry)
        if entry["target"] is not None:  # None: no target (an env that renders a frame per step)
            op, _, number = entry["target"].partition(" ")
            assert op in ("<=", ">=", "<", ">") and math.isfinite(float(number)), (name, entry["target"])
        assert entry["unit"] == "ratio" and isinstance(entry["note"], str) and entry["note"], (name, entry)


def test_env_step_benchmark_returns_its_headline_ratios():
    result = _run("env-step")
    expected = [f"env_step_ratio_raw[{env_id}]" for env_id in lab.list_envs()] + ["env_step_ratio_dm_control"]
    _check_headline(result["headline"], expected)
    assert result["headline"]["env_step_ratio_raw[lab/CartPole-v0]"]["target"] == "<= 1.5"
    assert result["headline"]["env_step_ratio_raw[lab/ArmPole-v0]"]["target"] == "<= 4"  # its servo (issue 35)
    assert result["headline"]["env_step_ratio_raw[lab/MothFlight-v0]"]["target"] is None  # it renders each step
    assert result["headline"]["env_step_ratio_dm_control"]["target"] == "<= 0.33"


@pytest.mark.parametrize("env_id", ["lab/ArmPole-v0", "lab/CartPole-v0"])
def test_the_bare_loop_replays_the_envs_own_trajectory(env_id):
    """env-step's raw candidate writes the controls recorded from the env (each physics step's,
    where the arm's servo sets them) from the env's start (actuator states too): it reaches the
    env's very state, so the two time the same physics (before, the arm's bare loop held each
    step's last torques open loop and diverged after 1.5 s)."""
    import mujoco
    import numpy as np

    from benchmarks.env import _physics_step_controls

    env = lab.make(env_id)
    base = env.unwrapped
    physics = base.physics.simulation
    actions = np.random.default_rng(0).uniform(base.action_space.low, base.action_space.high, (120, *base.action_space.shape)) * 0.2
    env.reset(seed=0)
    start = (physics.data.qpos.copy(), physics.data.qvel.copy(), physics.data.act.copy())
    controls = _physics_step_controls(env, getattr(base.task, "servo", None), actions, physics.n_substeps)
    data = mujoco.MjData(physics.model)
    mujoco.mj_resetDataKeyframe(physics.model, data, physics.model.key("home").id)
    data.qpos[:], data.qvel[:], data.act[:] = start
    for step in controls:
        for ctrl in step:
            data.ctrl[:] = ctrl
            mujoco.mj_step(physics.model, data)
    assert data.qpos.tobytes() == physics.data.qpos.tobytes() and data.qvel.tobytes() == physics.data.qvel.tobytes()


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_env_render_benchmark_returns_its_headline_ratios():
    result = _run("env-render")
    expected = [f"render_ratio_raw[{env_id}:render]" for env_id in lab.list_envs()]
    expected += ["render_ratio_raw[lab/CartPole-v0:camera=side]", "render_ratio_raw[lab/Pendulum-v0:camera=front]"]
    _check_headline(result["headline"], expected)
    assert all(e["target"] == ">= 0.9" for e in result["headline"].values())
    # The lab's frames are the bare renderer's frames (same scene, flags, camera and size).
    assert all(d["frames_identical"] for k, d in result["detail"].items() if ":" in k)


def test_moth_view_benchmark_returns_its_headline_ratio_over_identical_frames():
    result = _run("moth-view")
    _check_headline(result["headline"], ["moth_view_ratio_raw"])
    assert result["detail"]["frames_identical"]  # hiding the fogged-out trunks changes no pixel


def test_arm_pole_hour_benchmark_returns_its_headline_ratios():
    result = _run("arm-pole-hour")
    _check_headline(result["headline"], ["arm_pole_real_time_factor", "arm_pole_controller_share"])
    assert result["detail"]["hour_wall_s"] > 0
