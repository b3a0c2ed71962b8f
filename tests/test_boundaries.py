"""Issue 14's bad inputs, one test each: refused at the boundary where they enter, with one line
that names what is wrong, and nothing changed or half-written (the fuzz suites,
tests/test_fuzz_*.py, keep the general properties)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import lab
from lab.data import Demonstrations, Trajectory
from lab.learners.policy_id.n4sid import N4SIDPolicy
from lab.learners.policy_id.reactive import KernelPolicy
from lab.learners.rfwr import RFWR
from lab.sim import ModelError, load_model
from lab.sim.render import VideoWriter


@pytest.mark.parametrize(("overrides", "field"), [
    ({"actuator_noise_std": -1}, "actuator_noise_std"),
    ({"actuator_noise_std": float("nan")}, "actuator_noise_std"),
    ({"sensor_noise_std": {"pole_angle": -1}}, "sensor_noise_std['pole_angle']"),
    ({"disturbance_std": {"slider": float("nan")}}, "disturbance_std['slider']"),
    ({"sensor_noise_std": 0.1}, "sensor_noise_std"),  # was: 'float' object is not iterable
    ({"control_rate_hz": 0}, "control_rate_hz"),  # was: ZeroDivisionError
    ({"control_rate_hz": 7}, "control_rate_hz"),  # does not divide the physics rate
    ({"observation_delay": 1e9}, "observation_delay"),
    ({"actuator_noise_std": [0.1, 0.1, 0.1]}, "actuator_noise_std"),  # one actuator
    ({"render_camera": "nope"}, "render_camera"),  # was: accepted at make, refused at render()
])
def test_a_meaningless_env_setting_is_refused_naming_its_field(overrides, field):
    with pytest.raises(ValueError) as refused:
        lab.make("lab/CartPole-v0", **overrides)
    assert f"CartPoleConfig.{field}" in str(refused.value) and "\n" not in str(refused.value)


@pytest.mark.parametrize("env_id", ["lab/MothFlight-v0", "lab/Slotcar-v0", "lab/Pendulum-v0"])
@pytest.mark.parametrize("delay", [1e9, 1e300])
def test_an_observation_delay_longer_than_the_episode_is_refused_at_make(env_id, delay):
    """Was: MemoryError (MuJoCo's sensor history of 1e9 s) or OverflowError (1e300) at make."""
    with pytest.raises(ValueError, match=r"observation_delay must be at most episode_seconds") as refused:
        lab.make(env_id, observation_delay=delay)
    assert "\n" not in str(refused.value)


@pytest.mark.parametrize(("env_id", "joint", "std"), [("lab/Slotcar-v0", "x", 1e4), ("lab/MothFlight-v0", "yaw", 1e8)])
def test_a_divergence_names_the_setting_most_likely_to_blame(env_id, joint, std):
    """Was: ``SimulationError: mjWARN_BADQACC`` at ``step``, no setting named."""
    from lab.sim import SimulationError

    env = lab.make(env_id, disturbance_std={joint: std}, render_width=32, render_height=32)
    env.reset(seed=0)
    with pytest.raises(SimulationError, match=rf"most likely to blame: \w+Config.disturbance_std = {{'{joint}': {std!r}}}"):
        for _ in range(400):
            env.step(np.zeros(env.action_space.shape))


def test_reset_options_and_actions_of_the_wrong_kind_are_refused_naming_what_was_given():
    env = lab.make("lab/CartPole-v0")
    with pytest.raises(ValueError, match=r"reset options must be a dict such as \{'state': s\}, got 'state'"):
        env.reset(options="state")  # was: unknown reset options ['a', 'e', 's', 't']
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action is None; give an array of shape \(1,\)"):
        env.step(None)  # was: action[0] is nan


@pytest.mark.parametrize("env_id", ["lab/SlotcarSeen-v0", "moth"])
def test_lab_render_refuses_a_learner_on_camera_observations_before_fitting(env_id, tmp_path, capsys):
    """Was: the learner fitted, then 'observation cannot be converted to a float vector ... dict'."""
    from lab.cli import main

    code = main(["render", env_id, "--policy", "ridge", "--demo", str(tmp_path / "none.npz"), "--out",
                 str(tmp_path / "v.mp4")])
    assert code == 2 and "acts on an observation vector" in capsys.readouterr().err and not list(tmp_path.iterdir())


def test_lab_verify_refuses_zero_jobs_as_lab_run_does(capsys):
    from lab.cli import main

    with pytest.raises(SystemExit) as refused:
        main(["verify", "cartpole-lqr", "--jobs", "0"])
    assert refused.value.code == 2 and "--jobs" in capsys.readouterr().err


def test_render_mode_human_is_refused_by_make_not_at_reset():
    with pytest.raises(ValueError, match="render_mode must be one of"):
        lab.make("lab/Pendulum-v0", render_mode="human")


def test_an_mjcf_timestep_that_is_not_positive_is_refused_at_load(tmp_path):
    path = tmp_path / "m.xml"
    path.write_text('<mujoco><option timestep="-1"/><worldbody><body><joint type="hinge"/>'
                    '<geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(ModelError, match=r"timestep> must be a finite positive number of seconds, got -1"):
        load_model(path)


def test_an_rfwr_sample_that_could_overflow_its_statistics_is_refused_and_changes_nothing():
    model = RFWR(2, 1)
    rng = np.random.default_rng(0)
    model.update_batch(rng.uniform(-1, 1, (50, 2)), rng.uniform(-1, 1, 50))
    before = model.fields.rows[: model.n_fields].copy(), model.n_updates_
    with pytest.raises(ValueError, match=r"y\[0\] is 1e\+160, beyond ±1e\+30"):
        model.update([0.1, 0.2], [1e160])  # was: 80 state entries inf, a RuntimeWarning only
    with pytest.raises(ValueError, match=r"X\[3, 1\] is -1e\+40"):
        model.update_batch(np.r_[np.zeros((3, 2)), [[0.0, -1e40]]], np.zeros(4))
    np.testing.assert_array_equal(model.fields.rows[: model.n_fields], before[0])
    assert model.n_updates_ == before[1]


def _demos(actions: np.ndarray) -> Demonstrations:
    rng = np.random.default_rng(1)
    n = actions.shape[0]
    trajectories = [Trajectory(np.arange(n) / 50.0, rng.normal(size=(n, 2)), actions, name=f"d{i}") for i in range(2)]
    return Demonstrations(trajectories=trajectories, observation_names=("a", "b"), action_names=("u",), rate_hz=50.0)


def test_n4sid_refuses_an_order_its_horizon_cannot_identify_and_actions_without_variation():
    walk = np.cumsum(np.random.default_rng(2).normal(size=(400, 1)), axis=0) * 0.1
    with pytest.raises(ValueError, match=r"order=100 is more than pbsid with horizon=10 and 1 action\(s\) can "
                                         r"identify \(at most 10\)"):
        N4SIDPolicy(order=100).fit(_demos(walk))  # was: silently fitted order 10
    with pytest.raises(ValueError, match=r"actions\[:, 0\] is constant \(0\) over all the data"):
        N4SIDPolicy(order=2).fit(_demos(np.zeros((400, 1))))  # was: LAPACK's DLASCL message, LinAlgError


def test_a_bandwidth_scale_outside_its_range_is_refused():
    with pytest.raises(ValueError, match=r"bandwidth_scale must be a finite number in \[1e-06, 1e\+06\]"):
        KernelPolicy(bandwidth_scale=1e300).fit(_demos(np.ones((100, 1)) + np.arange(100)[:, None]))


def test_cli_out_is_checked_before_any_work(tmp_path):
    folder = tmp_path / "d.npz"
    folder.mkdir()
    result = subprocess.run([sys.executable, "-m", "lab.cli", "demo", "cartpole", "--seconds", "1", "--out", str(folder)],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 2 and "is a folder" in result.stderr
    assert list(tmp_path.iterdir()) == [folder] and not list(folder.iterdir())  # nothing written


@pytest.mark.parametrize(("argv", "message"), [
    # was: "[Errno 2] No such file or directory: '/proc/.x.npz.3ys4rzr5.partial'" after the rollout
    (["--seconds", "1", "--out", "/proc/x.npz"], "cannot write '/proc/x.npz': '/proc' is not a writable folder"),
    (["--seconds", "0.01", "--out", "{tmp}/x.npz"], "--seconds 0.01 is under one control step of slotcar"),  # was: steps must be >= 1
    (["--seconds", "1", "--set", "control_rate_hz=NaN", "--out", "{tmp}/x.npz"],  # was: cannot convert float NaN to integer
     "SlotcarConfig.control_rate_hz must be a finite number > 0, got nan"),
])
def test_lab_demo_refuses_bad_arguments_before_any_work_naming_them(argv, message, tmp_path, capsys):
    from lab.cli import main

    try:
        code = main(["demo", "slotcar", *(a.replace("{tmp}", str(tmp_path)) for a in argv)])
    except SystemExit as exit_:  # argparse's own refusals
        code = exit_.code
    assert code == 2 and message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_killed_video_writers_temp_file_is_removed_by_the_next_writer(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".v.mp4.{int(dead.stdout)}.x1.partial.mp4"  # a writer that no longer runs
    alive = tmp_path / f".v.mp4.{os.getpid()}.x2.partial.mp4"  # this process: still writing
    stale.write_bytes(b"half a video")
    alive.write_bytes(b"in progress")
    with VideoWriter(tmp_path / "v.mp4", 30) as writer:
        writer.write(np.zeros((16, 16, 3), np.uint8))
    assert not stale.exists() and alive.exists() and (tmp_path / "v.mp4").stat().st_size > 0
