"""The `lab` command as a user runs it: list, compile, demo, render."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

import lab
import lab.domains as suite
from lab.cli import main
from lab.data import equal, from_minari, load_npz, to_minari
from lab.sim import read_video


def test_console_script_lists_envs_experts_and_models():
    exe = shutil.which("lab", path=str(__import__("pathlib").Path(sys.executable).parent))
    assert exe, "the `lab` console script is not installed next to this Python"
    out = subprocess.run([exe, "list"], capture_output=True, text=True, check=True).stdout
    for env_id in lab.list_envs():
        assert env_id in out
    for domain in suite.domains():  # the suite, keyed consistently: domain, model folder, experts
        assert domain.name in out and f"models/{domain.model}/" in out
        assert all(expert.name in out for expert in domain.experts)


def test_compile_leaves_nothing_for_an_experiments_learning_run_to_compile(capsys):
    """After `lab compile`, the swing-up experiments' own learning runs (the default learner
    with DYNA, and the ablation's RBF critic with the true model) compile no kernel: every
    dispatcher they call already has its signature (loaded from the cache or compiled here)."""
    from numba.core.registry import CPUDispatcher

    import lab.harness  # noqa: F401  (installs lab_experiments)
    import lab.learners.ctd.compiled as ctd_kernels
    import lab.learners.policy_id.subspace as subspace_kernels
    import lab.learners.rfwr.compiled as rfwr_kernels
    from lab_experiments._swingup import swingup_record

    assert main(["compile"]) == 0 and "numba kernels compiled or loaded" in capsys.readouterr().out
    dispatchers = [f for module in (ctd_kernels, rfwr_kernels, subspace_kernels) for f in vars(module).values()
                   if isinstance(f, CPUDispatcher)]
    before = {f: len(f.signatures) for f in dispatchers}
    called = {f.py_func.__name__ for f, n in before.items() if n}  # the entry points Python calls
    assert {"real_trial", "mental_trial", "step_rows", "evaluate", "_predictor_errors"} <= called, called
    swingup_record(1, trials=2, trial_seconds=0.5, mental_trials=1)
    swingup_record(1, trials=2, trial_seconds=0.5, critic="rbf", model="true", control="value_gradient")
    assert {f: len(f.signatures) for f in dispatchers} == before


def test_demo_records_30_s_at_60_hz_that_round_trips_through_npz_and_minari(tmp_path, capsys):
    out = tmp_path / "demo.npz"
    assert main(["demo", "cartpole", "--seconds", "30", "--out", str(out), "--set", "actuator_noise_std=0.5"]) == 0
    assert "1800 steps at 60 Hz" in capsys.readouterr().out
    demos = load_npz(out)
    (traj,) = demos
    assert traj.T == 1800 and traj.observations.shape == (1800, 4) and traj.actions.shape == (1800, 1)
    np.testing.assert_allclose(np.diff(traj.t), 1 / 60, rtol=1e-9)
    assert demos.observation_names == ("x", "x_dot", "theta", "theta_dot") and demos.action_names == ("F",)
    assert demos.units["F"] == "N" and demos.rate_hz == 60.0 and demos.source == "expert:lqr"
    assert not traj.info["terminated"]
    # The expert balanced: the pole stayed well inside 12 degrees.
    assert np.max(np.abs(traj.states[:, 2])) < np.deg2rad(12)
    back = from_minari(to_minari(demos, "lab/cartpole-demo-v0", data_path=tmp_path / "minari"))
    assert equal(back, demos)


def test_demo_is_deterministic_per_seed(tmp_path):
    paths = [tmp_path / f"{i}.npz" for i in range(3)]
    for path, seed in zip(paths, [3, 3, 4]):
        main(["demo", "cartpole", "--seconds", "2", "--seed", str(seed), "--out", str(path),
              "--set", "actuator_noise_std=0.5"])
    a, b, c = (load_npz(p) for p in paths)
    assert equal(a, b) and not equal(a, c)


def test_render_writes_a_playable_mp4(tmp_path, capsys):
    out = tmp_path / "video.mp4"
    assert main(["render", "cartpole", "--policy", "expert", "--seconds", "2", "--width", "160", "--height", "120",
                 "--camera", "track", "--out", str(out)]) == 0
    frames = read_video(out)
    assert frames.shape == (121, 120, 160, 3)  # the initial frame plus one per control step
    assert frames.std() > 10
    assert "121 frames" in capsys.readouterr().out


def test_render_drives_a_policy_learned_from_a_demonstration(tmp_path, capsys):
    demo = tmp_path / "demo.npz"
    assert main(["demo", "cartpole", "--seconds", "20", "--out", str(demo), "--set", "actuator_noise_std=0.5"]) == 0
    out = tmp_path / "ridge.mp4"
    # The columns in another order: the learner and the env it drives must see the same order.
    assert main(["render", "cartpole", "--policy", "ridge", "--demo", str(demo), "--observe", "theta,theta_dot,x,x_dot",
                 "--seconds", "5", "--width", "160", "--height", "120", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "fitted ridge on 1200 steps" in said and "['theta', 'theta_dot', 'x', 'x_dot']" in said
    assert "ran to the end" in said  # the linear policy learned from the LQR expert balances for 5 s
    assert read_video(out).shape[0] == 301


@pytest.mark.parametrize("argv, named", [
    (["--policy", "ridge"], "give --demo FILE.npz"),
    (["--policy", "ridge", "--demo", "{demo}", "--observe", "theta,tilt"], "demo.npz: unknown or no labels ['tilt']"),
    (["--policy", "expert", "--demo", "{demo}"], "--policy expert learns nothing"),
    (["--policy", "ridge", "--demo", "{missing}"], "missing.npz"),
])
def test_a_learned_policy_without_usable_demonstrations_is_refused(tmp_path, capsys, argv, named):
    demo = tmp_path / "demo.npz"
    assert main(["demo", "cartpole", "--seconds", "1", "--out", str(demo)]) == 0
    argv = [a.format(demo=demo, missing=tmp_path / "missing.npz") for a in argv]
    assert main(["render", "cartpole", *argv, "--seconds", "1", "--out", str(tmp_path / "v.mp4")]) == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / "v.mp4").exists()


def test_bad_input_fails_clearly_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "demo.npz"
    assert main(["demo", "cartpole", "--out", str(out), "--set", "no_such_field=1"]) == 2
    assert "no_such_field" in capsys.readouterr().err
    assert main(["render", "cartpole", "--camera", "nope", "--seconds", "1", "--out", str(tmp_path / "v.mp4")]) == 2
    assert "render_camera 'nope' is not a camera of cartpole; cameras: ['side', 'track']" in capsys.readouterr().err
    assert main(["demo", "nowhere", "--out", str(out)]) == 2
    assert "unknown environment" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_demo_into_a_new_folder_and_at_another_rate(tmp_path, capsys):
    out = tmp_path / "new" / "folder" / "demo.npz"
    assert main(["demo", "cartpole", "--seconds", "1", "--out", str(out), "--set", "control_rate_hz=30"]) == 0
    assert "30 steps at 30 Hz (1.0 s)" in capsys.readouterr().out
    assert load_npz(out)[0].T == 30
    assert oct(out.stat().st_mode & 0o777) != oct(0o600)  # readable by others, not owner-only


def test_episode_length_follows_the_config():
    env = lab.make("cartpole", episode_seconds=1.0, initial_angle_spread=0.0)
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step([0.0])
        steps += 1
    assert steps == 60




@pytest.mark.parametrize("argv, named", [
    (["render", "cartpole", "--width", "0"], "argument --width: must be a positive integer, got '0'"),
    (["render", "cartpole", "--height", "-5"], "argument --height: must be a positive integer, got '-5'"),
    (["demo", "cartpole", "--seed", "-1"], "argument --seed: must be a non-negative integer (a seed), got '-1'"),
    (["demo", "cartpole", "--seconds", "nan"], "argument --seconds: must be a positive, finite number of seconds"),
    (["demo", "cartpole", "--episodes", "0"], "argument --episodes: must be a positive integer, got '0'"),
])
def test_bad_numbers_on_the_command_line_are_refused_in_one_line_before_any_work(tmp_path, capsys, argv, named):
    out = tmp_path / ("x.mp4" if argv[0] == "render" else "x.npz")
    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--out", str(out)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())  # nothing written, not even a temp file


@pytest.mark.parametrize("domain", [d.name for d in suite.domains()])
def test_every_domains_demo_exports_to_minari_and_minari_alone_reads_it_back(domain, tmp_path, monkeypatch, capsys):
    """`lab demo NAME --minari ID`: Minari's own load_dataset reads the demonstration back bit for
    bit, and its recover_environment() rebuilds the env it was recorded in."""
    import minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    dataset_id = f"lab/{domain.replace('_', '-')}-demo-v0"
    out = tmp_path / "demo.npz"
    assert main(["demo", domain, "--seconds", "1", "--out", str(out), "--minari", dataset_id]) == 0
    assert f"wrote Minari dataset {dataset_id}" in capsys.readouterr().out
    dataset = minari.load_dataset(dataset_id)
    demos = load_npz(out)
    assert equal(from_minari(dataset), demos)
    env = dataset.recover_environment()
    assert env.spec.id == demos.env_id and env.observation_space == dataset.observation_space
    env.close()
    # The same id again is refused by name, and the .npz written before it stays whole.
    assert main(["demo", domain, "--seconds", "1", "--out", str(out), "--minari", dataset_id]) == 2
    assert "already exists" in capsys.readouterr().err and equal(load_npz(out), demos)
