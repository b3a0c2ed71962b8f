"""lab.data: validation, bit-exact .npz and Minari round trips, and refusals that say where."""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from lab.data import (
    DemonstrationError,
    Demonstrations,
    Trajectory,
    equal,
    from_minari,
    load_npz,
    save_npz,
    to_minari,
)

RATE_HZ = 60.0
T = 1800  # 30 s at 60 Hz, the cart-pole demonstration's length


def make_trajectory(seed: int, n: int = T, name: str = "", images: bool = False) -> Trajectory:
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(n, 4))
    observations = states + 0.01 * rng.normal(size=(n, 4))
    # Values a lossy path would change: signed zero, a subnormal, the largest double.
    observations[0, :3] = [-0.0, 5e-324, np.finfo(np.float64).max]
    return Trajectory(
        t=np.arange(n) / RATE_HZ,
        observations=observations,
        actions=rng.normal(size=(n, 1)),
        states=states,
        images={"front": rng.integers(0, 256, size=(n, 6, 5, 3), dtype=np.uint8)} if images else None,
        info={"seed": seed, "x0": float(states[0, 0]), "converged": True, "note": "lqr",
              "none": None},
        name=name,
    )


def make_demos(*trajectories: Trajectory) -> Demonstrations:
    return Demonstrations(
        trajectories=trajectories or (make_trajectory(0, name="demo-0"),
                                      make_trajectory(1, n=600, name="demo-1")),
        observation_names=("x", "x_dot", "theta", "theta_dot"),
        action_names=("F",),
        state_names=("x", "x_dot", "theta", "theta_dot"),
        units={"x": "m", "x_dot": "m/s", "theta": "rad", "theta_dot": "rad/s", "F": "N"},
        rate_hz=RATE_HZ,
        env_id="lab/CartPole-v0",
        source="expert:lqr",
    )


@pytest.fixture
def demos() -> Demonstrations:
    return make_demos()


@pytest.fixture
def saved(tmp_path: Path, demos: Demonstrations) -> Path:
    return save_npz(demos, tmp_path / "demos.npz")


def rewrite(path: Path, **entries: np.ndarray) -> None:
    """Replace entries of a saved archive with raw arrays, bypassing all validation."""
    with np.load(path, allow_pickle=False) as npz:
        contents = {key: npz[key] for key in npz.files}
    contents.update({key.replace("__", "/"): value for key, value in entries.items()})
    with open(path, "wb") as file:
        np.savez(file, **contents)


def raw(path: Path, key: str) -> np.ndarray:
    with np.load(path, allow_pickle=False) as npz:
        return npz[key].copy()


# ------------------------------------------------------------------------------------------
# Trajectory and Demonstrations
# ------------------------------------------------------------------------------------------


def test_trajectory_copies_and_freezes_its_arrays():
    t = np.arange(5) / RATE_HZ
    observations = np.arange(10, dtype=np.float32).reshape(5, 2)
    actions = np.arange(5).reshape(5, 1)  # integers are fine; they become float64
    traj = Trajectory(t, observations, actions)

    observations[0, 0] = 99.0
    actions[:] = -1
    t[0] = -5.0
    assert traj.observations[0, 0] == 0.0
    assert np.array_equal(traj.actions[:, 0], np.arange(5.0))
    assert traj.t[0] == 0.0
    assert traj.observations.dtype == traj.actions.dtype == np.float64
    assert not np.shares_memory(traj.observations, observations)
    with pytest.raises(ValueError, match="read-only"):
        traj.observations[0, 0] = 1.0
    assert traj.T == 5 and traj.dt == pytest.approx(1 / RATE_HZ)
    assert traj.info == {} and traj.states is None and traj.images is None


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"observations": "nan"}, r"observations\[12, 3\] is nan"),
        ({"actions": "inf"}, r"actions\[7, 0\] is inf"),
        ({"actions": "short"}, r"actions has shape \(1799, 1\); expected 1800 rows"),
        ({"observations": "1d"}, r"observations has shape \(1800,\); expected a 2-D array"),
        ({"t": "repeat"}, r"t is not strictly increasing at index 100"),
        ({"states": "bool"}, r"states has dtype bool"),
        ({"images": "float"}, r"images\['front'\] has dtype float64; expected uint8"),
        ({"images": "bare"}, r"images is a ndarray; expected a mapping of camera name"),
        ({"images": "few"}, r"images\['front'\] has shape \(1799, 2, 2, 3\); expected \(T, H, W, C\) "
                              r"with T = 1800"),
    ],
)
def test_trajectory_refuses_bad_fields(change, message):
    good = make_trajectory(0)
    fields = {"t": good.t.copy(), "observations": good.observations.copy(),
              "actions": good.actions.copy(), "states": good.states.copy()}
    (key, how), = change.items()
    if how == "nan":
        fields[key][12, 3] = np.nan
    elif how == "inf":
        fields[key][7, 0] = np.inf
    elif how == "short":
        fields[key] = fields[key][:-1]
    elif how == "1d":
        fields[key] = fields[key][:, 0]
    elif how == "repeat":
        fields[key][100] = fields[key][99]
    elif how == "bool":
        fields[key] = fields[key] > 0
    elif how == "float":
        fields[key] = {"front": np.zeros((T, 2, 2, 3))}
    elif how == "bare":
        fields[key] = np.zeros((T, 2, 2, 3), dtype=np.uint8)
    elif how == "few":
        fields[key] = {"front": np.zeros((T - 1, 2, 2, 3), dtype=np.uint8)}
    with pytest.raises(DemonstrationError, match=message):
        Trajectory(**fields)


def test_demonstrations_checks_widths_units_and_rate():
    demos = make_demos()
    narrow = Trajectory(np.arange(3.0), np.zeros((3, 3)), np.zeros((3, 1)), states=np.zeros((3, 4)))
    expected = r"trajectory 2 \(''\): observations has shape \(3, 3\); expected \(3, 4\)"
    with pytest.raises(DemonstrationError, match=expected):
        make_demos(*demos, narrow)
    stateless = Trajectory(np.arange(3.0), np.zeros((3, 4)), np.zeros((3, 1)))
    with pytest.raises(DemonstrationError, match=r"trajectory 0 \(''\): states is missing"):
        make_demos(stateless)
    with pytest.raises(DemonstrationError, match="units names 'v'"):
        Demonstrations(trajectories=demos.trajectories, observation_names=demos.observation_names,
                       action_names=("F",), state_names=demos.state_names, units={"v": "m/s"},
                       rate_hz=RATE_HZ)
    for rate in (0.0, -60.0, np.inf, np.nan):
        with pytest.raises(DemonstrationError, match="rate_hz"):
            Demonstrations(trajectories=demos.trajectories,
                           observation_names=demos.observation_names, action_names=("F",),
                           state_names=demos.state_names, rate_hz=rate)
    with pytest.raises(DemonstrationError, match="name repeats trajectory 0"):
        make_demos(demos[0], demos[0])


@pytest.mark.parametrize(("times", "where"), [
    (np.r_[np.arange(5), 100 + np.arange(5, 10)] / RATE_HZ, r"t\[5\] - t\[4\]"),  # a 100-step gap
    (np.arange(10) * 10 / RATE_HZ, r"t\[1\] - t\[0\]"),  # ten times the stated period
    (np.arange(10) / (2 * RATE_HZ), r"t\[1\] - t\[0\]"),  # half of it
])
def test_demonstrations_refuse_a_time_axis_off_the_stated_rate(times, where):
    """A gap or a wrong rate would change what a learner reads as one step: refused, naming the
    trajectory and the interval; the tolerance (10 %) admits a logger's jitter."""
    n = len(times)
    traj = Trajectory(times, np.zeros((n, 4)), np.zeros((n, 1)), states=np.zeros((n, 4)), name="gappy")
    with pytest.raises(DemonstrationError, match=r"trajectory 0 \('gappy'\): " + where):
        make_demos(traj)
    jitter = np.arange(n) / RATE_HZ + np.r_[0.0, 0.05 / RATE_HZ * np.sin(np.arange(1, n))]
    make_demos(Trajectory(jitter, np.zeros((n, 4)), np.zeros((n, 1)), states=np.zeros((n, 4))))


def test_demonstrations_indexing_and_concatenation(demos):
    assert len(demos) == 2
    assert demos["demo-1"] is demos[1] is demos[-1]
    assert [traj.name for traj in demos] == ["demo-0", "demo-1"]
    with pytest.raises(KeyError, match="demo-9"):
        demos["demo-9"]
    actions = demos.concatenate("actions")
    assert actions.shape == (T + 600, 1)
    assert np.array_equal(actions[T:], demos[1].actions)
    with pytest.raises(ValueError, match="no images"):
        demos.concatenate("images")


# ------------------------------------------------------------------------------------------
# .npz
# ------------------------------------------------------------------------------------------


def test_npz_round_trip_is_bit_identical(tmp_path):
    demos = make_demos(make_trajectory(0, name="demo-0", images=True),
                       make_trajectory(1, n=7, name="demo-1", images=True))
    loaded = load_npz(save_npz(demos, tmp_path / "demos.npz"))

    assert equal(loaded, demos)
    assert loaded[0].observations.tobytes() == demos[0].observations.tobytes()
    assert np.signbit(loaded[0].observations[0, 0])  # -0.0 survived
    assert loaded[1].info == demos[1].info and type(loaded[1].info["seed"]) is int
    assert loaded.units == demos.units and loaded.source == "expert:lqr"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos.npz"]


def test_equal_sees_a_single_flipped_bit(demos):
    observations = demos[0].observations.copy()
    observations[5, 2] = np.nextafter(observations[5, 2], np.inf)
    other = make_demos(Trajectory(demos[0].t, observations, demos[0].actions,
                                  states=demos[0].states, info=demos[0].info, name="demo-0"),
                       demos[1])
    assert equal(demos, demos) and not equal(other, demos)


@pytest.mark.parametrize(
    ("entries", "message"),
    [
        ("nan_observations", r"trajectory 0 \('demo-0'\): observations\[12, 3\] is nan"),
        ("inf_actions", r"trajectory 1 \('demo-1'\): actions\[7, 0\] is inf"),
        ("short_actions", r"trajectory 0 \('demo-0'\): actions has shape \(1799, 1\); "
                          r"expected 1800 rows"),
        ("flat_observations", r"trajectory 0 \('demo-0'\): observations has shape \(1800,\); "
                              r"expected a 2-D array of shape \(T, do\)"),
        ("time_goes_back", r"trajectory 1 \('demo-1'\): t is not strictly increasing at index 300"),
        ("missing_array", r"trajectory 1 \('demo-1'\): missing array 'traj_1/actions'"),
        ("future_version", r"format version 3 is not supported"),
        ("no_meta", r"no 'meta' entry"),
    ],
)
def test_load_refuses_bad_contents_naming_file_trajectory_and_field(saved, entries, message):
    if entries == "nan_observations":
        observations = raw(saved, "traj_0/observations")
        observations[12, 3] = np.nan
        rewrite(saved, traj_0__observations=observations)
    elif entries == "inf_actions":
        actions = raw(saved, "traj_1/actions")
        actions[7, 0] = np.inf
        rewrite(saved, traj_1__actions=actions)
    elif entries == "short_actions":
        rewrite(saved, traj_0__actions=raw(saved, "traj_0/actions")[:-1])
    elif entries == "flat_observations":
        rewrite(saved, traj_0__observations=raw(saved, "traj_0/observations")[:, 0])
    elif entries == "time_goes_back":
        t = raw(saved, "traj_1/t")
        t[300] = t[299] - 1.0
        rewrite(saved, traj_1__t=t)
    elif entries == "missing_array":
        with np.load(saved) as npz:
            contents = {k: npz[k] for k in npz.files if k != "traj_1/actions"}
        np.savez(saved, **contents)
    elif entries == "future_version":
        meta = str(raw(saved, "meta")).replace('"version": 2', '"version": 3')
        rewrite(saved, meta=np.array(meta))
    elif entries == "no_meta":
        with np.load(saved) as npz:
            contents = {k: npz[k] for k in npz.files if k != "meta"}
        np.savez(saved, **contents)

    with pytest.raises(DemonstrationError, match=re.escape(str(saved)) + ".*" + message):
        load_npz(saved)


def test_load_refuses_truncated_foreign_and_missing_files(saved, tmp_path):
    data = saved.read_bytes()
    saved.write_bytes(data[: len(data) // 2])
    with pytest.raises(DemonstrationError, match=re.escape(str(saved)) + ": not a readable .npz"):
        load_npz(saved)

    text = tmp_path / "notes.npz"
    text.write_text("x, theta\n0.0, 0.1\n")
    with pytest.raises(DemonstrationError, match=re.escape(str(text)) + ": not a readable .npz") as refused:
        load_npz(text)
    assert "zip archive" in str(refused.value) and "pickle" not in str(refused.value)  # not NumPy's guess

    array = tmp_path / "array.npy"
    np.save(array, np.zeros(3))
    with pytest.raises(DemonstrationError, match=re.escape(str(array)) + ": is a .npy array"):
        load_npz(array)

    missing = tmp_path / "missing.npz"
    with pytest.raises(DemonstrationError, match=re.escape(str(missing)) + ": no such file"):
        load_npz(missing)


def test_failed_save_leaves_nothing_behind(tmp_path, demos):
    # Arrays that own their memory can be made writable again; save must re-validate.
    observations = demos[0].observations
    observations.flags.writeable = True
    observations[12, 3] = np.nan
    target = tmp_path / "demos.npz"
    expected = re.escape(str(target)) + r".*trajectory 0 .*observations\[12, 3\] is nan"
    with pytest.raises(DemonstrationError, match=expected):
        save_npz(demos, target)
    assert list(tmp_path.iterdir()) == []


def test_interrupted_save_keeps_the_previous_file(tmp_path, demos, monkeypatch):
    target = save_npz(demos, tmp_path / "demos.npz")
    before = target.read_bytes()

    def write_half_then_fail(file, **arrays):
        file.write(b"PK\x03\x04 partial")
        raise OSError("disk full")

    monkeypatch.setattr("lab.data.npz.np.savez_compressed", write_half_then_fail)
    with pytest.raises(OSError, match="disk full"):
        save_npz(make_demos(make_trajectory(7)), target)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["demos.npz"]


# ------------------------------------------------------------------------------------------
# Minari
# ------------------------------------------------------------------------------------------


def test_minari_round_trip_is_bit_identical(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    demos = make_demos(make_trajectory(0, name="demo-0", images=True),
                       make_trajectory(1, n=600, name="demo-1", images=True))
    dataset = to_minari(demos, "lab/cartpole/expert-v0")

    # The layout other Minari users see: T observations (a Dict: the vector, no sensor groups
    # being declared, and the camera), T - 1 real steps, cut off at the end.
    episode = dataset[0]
    assert episode.observations["observations"].shape == (T, 4) and episode.actions.shape == (T - 1, 1)
    assert episode.observations["front"].shape == (T, 6, 5, 3)
    assert np.array_equal(episode.actions, demos[0].actions[:-1])
    assert episode.truncations[-1] and not episode.truncations[:-1].any()
    assert not episode.terminations.any()
    assert (tmp_path / "lab/cartpole/expert-v0/data/main_data.hdf5").is_file()

    import minari

    reloaded = from_minari(minari.load_dataset("lab/cartpole/expert-v0"))
    assert equal(reloaded, demos)
    assert equal(from_minari("lab/cartpole/expert-v0"), demos)
    assert reloaded[1].images["front"].tobytes() == demos[1].images["front"].tobytes()  # not JPEG-compressed
    assert np.signbit(reloaded[0].observations[0, 0])


def test_minari_arrays_are_gzipped_losslessly_unless_asked_not_to(tmp_path):
    import h5py

    n = 300
    frames = np.zeros((n, 32, 96, 3), dtype=np.uint8)  # mostly sky, as the moth's eye sees it
    frames[:, 20:, :, 1] = np.arange(96, dtype=np.uint8)
    traj = make_trajectory(0, n=n, name="demo-0")
    traj = Trajectory(traj.t, traj.observations, traj.actions, traj.states, name="demo-0", images={"eye": frames})
    demos = make_demos(traj)
    packed = to_minari(demos, "packed-v0", data_path=tmp_path)
    raw = to_minari(demos, "raw-v0", data_path=tmp_path, compress=False)

    def filters(dataset_id):
        found = {}
        with h5py.File(tmp_path / dataset_id / "data" / "main_data.hdf5") as f:
            f.visititems(lambda name, item: found.update({name: item.compression})
                         if isinstance(item, h5py.Dataset) and item.shape else None)
        return found

    assert set(filters("packed-v0").values()) == {"gzip"}
    assert set(filters("raw-v0").values()) == {None}
    assert filters("packed-v0").keys() == filters("raw-v0").keys()
    packed_mb, raw_mb = (os.path.getsize(tmp_path / d / "data" / "main_data.hdf5") for d in ("packed-v0", "raw-v0"))
    assert packed_mb < raw_mb / 5
    assert equal(from_minari(packed), demos) and equal(from_minari(raw), demos)
    for a, b in zip(packed, raw):  # what Minari itself reads: the same episodes, array for array
        assert a.observations["eye"].tobytes() == b.observations["eye"].tobytes()
        assert a.actions.tobytes() == b.actions.tobytes() and a.infos["t"].tobytes() == b.infos["t"].tobytes()
    assert packed.total_steps == raw.total_steps and packed.storage.metadata["dataset_size"] < raw.storage.metadata["dataset_size"]


def test_minari_export_refuses_to_overwrite(tmp_path, demos):
    to_minari(demos, "demos-v0", data_path=tmp_path)
    shorter = make_demos(make_trajectory(3, n=20, name="only"))
    with pytest.raises(DemonstrationError, match="'demos-v0' already exists.*overwrite=True"):
        to_minari(shorter, "demos-v0", data_path=tmp_path)
    assert equal(from_minari("demos-v0", data_path=tmp_path), demos)

    to_minari(shorter, "demos-v0", data_path=tmp_path, overwrite=True)
    assert equal(from_minari("demos-v0", data_path=tmp_path), shorter)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos-v0"]  # no staging left over


def test_minari_export_takes_a_relative_root(tmp_path, demos, monkeypatch):
    # Minari's HDF5 storage joined a relative root onto itself a second time.
    monkeypatch.chdir(tmp_path)
    to_minari(demos, "lab/relative-v0", data_path="datasets")
    assert equal(from_minari("lab/relative-v0", data_path="datasets"), demos)
    assert (tmp_path / "datasets" / "lab" / "relative-v0" / "data" / "metadata.json").is_file()


def test_minari_refusals(tmp_path, demos):
    with pytest.raises(DemonstrationError, match="not of the form"):
        to_minari(demos, "no-version", data_path=tmp_path)
    single = make_demos(make_trajectory(0, n=1))
    with pytest.raises(DemonstrationError, match=r"trajectory 0 \(''\) has T = 1"):
        to_minari(single, "single-v0", data_path=tmp_path)
    with pytest.raises(DemonstrationError, match=r"'absent-v0': not found at"):
        from_minari("absent-v0", data_path=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_foreign_minari_dataset_imports_with_a_rate(tmp_path, monkeypatch):
    import gymnasium as gym
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    rng = np.random.default_rng(0)
    buffer = EpisodeBuffer(observations=rng.normal(size=(11, 3)), actions=rng.normal(size=(10, 2)),
                           rewards=np.zeros(10), terminations=np.zeros(10, bool),
                           truncations=np.zeros(10, bool))
    def box(n: int) -> gym.spaces.Box:
        return gym.spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)

    with warnings.catch_warnings():  # minari warns about every unset author/description field
        warnings.simplefilter("ignore", UserWarning)
        dataset = minari.create_dataset_from_buffers(
            "foreign-v0", [buffer], observation_space=box(3), action_space=box(2))

    with pytest.raises(DemonstrationError, match="pass rate_hz="):
        from_minari(dataset)
    demos = from_minari(dataset, rate_hz=10.0)
    assert demos[0].T == 10 and demos.observation_names == ("o0", "o1", "o2")
    assert np.array_equal(demos[0].observations, buffer.observations[:10])
    assert np.array_equal(demos[0].t, np.arange(10) / 10.0)


# ------------------------------------------------------------------------------------------
# Cameras, sensor groups and the env spec
# ------------------------------------------------------------------------------------------


def make_stereo(seed: int, n: int = 40, name: str = "", cameras=("left", "right")) -> Trajectory:
    rng = np.random.default_rng(seed)
    base = make_trajectory(seed, n=n, name=name)
    return Trajectory(base.t, base.observations, base.actions, states=base.states, info=base.info, name=name,
                      images={c: rng.integers(0, 256, size=(n, 4, 6, 3), dtype=np.uint8) for c in cameras})


def make_stereo_demos(*trajectories: Trajectory, **overrides) -> Demonstrations:
    fields = dict(
        trajectories=trajectories or (make_stereo(0, name="a"), make_stereo(1, n=9, name="b")),
        observation_names=("x", "x_dot", "theta", "theta_dot"), action_names=("F",),
        state_names=("x", "x_dot", "theta", "theta_dot"), rate_hz=RATE_HZ,
        sensor_groups={"cart": ("x", "x_dot"), "pole": ("theta", "theta_dot")},
        cameras={"left": 60.0, "right": 30.0},
        env_spec={"id": "lab/Stereo-v0", "entry_point": "somewhere:Stereo", "kwargs": {"gains": (1.0, 2.0)},
                  "max_episode_steps": 40, "additional_wrappers": []},
    )
    return Demonstrations(**{**fields, **overrides})


def test_per_camera_images_and_groups_round_trip_npz_and_minari(tmp_path):
    demos = make_stereo_demos()
    assert demos.env_id == "lab/Stereo-v0"  # from the spec
    assert demos.env_spec["kwargs"] == {"gains": [1.0, 2.0]}  # as JSON will give it back
    assert list(demos.sensor_groups) == ["cart", "pole"]
    loaded = load_npz(save_npz(demos, tmp_path / "stereo.npz"))
    assert equal(loaded, demos) and list(loaded.sensor_groups) == ["cart", "pole"]
    with np.load(tmp_path / "stereo.npz") as npz:
        assert {"traj_0/images/left", "traj_0/images/right", "traj_1/images/left"} <= set(npz.files)

    # The spec names an env nobody can make: the spaces must then be given.
    with pytest.raises(DemonstrationError, match="cannot make env 'lab/Stereo-v0'.*pass observation_space="):
        to_minari(demos, "stereo-v0", data_path=tmp_path)
    import gymnasium as gym

    def box(n):
        return gym.spaces.Box(-np.inf, np.inf, (n,), np.float64)

    frames = gym.spaces.Box(0, 255, (4, 6, 3), np.uint8)
    space = gym.spaces.Dict({"cart": box(2), "pole": box(2), "left": frames, "right": frames})
    dataset = to_minari(demos, "stereo-v0", data_path=tmp_path, observation_space=space,
                        action_space=gym.spaces.Box(-50.0, 50.0, (1,), np.float64))
    assert sorted(dataset[0].observations) == ["cart", "left", "pole", "right"]
    assert dataset[1].observations["pole"].tobytes() == np.ascontiguousarray(demos[1].observations[:, 2:]).tobytes()
    assert dataset.spec.env_spec.id == "lab/Stereo-v0" and dataset.spec.env_spec.kwargs == {"gains": [1.0, 2.0]}
    assert equal(from_minari(dataset), demos)

    wrong = gym.spaces.Dict({"cart": box(2), "pole": box(2), "left": frames})
    with pytest.raises(DemonstrationError, match=r"observation_space must be a Dict with keys \['cart', 'left', "):
        to_minari(demos, "stereo-v1", data_path=tmp_path, observation_space=wrong, action_space=box(1))
    small = gym.spaces.Dict({"cart": box(2), "pole": box(2), "left": frames,
                             "right": gym.spaces.Box(0, 255, (2, 3, 3), np.uint8)})
    with pytest.raises(DemonstrationError, match=r"observation_space\['right'\] must be a uint8 Box of shape \(4, 6, 3\)"):
        to_minari(demos, "stereo-v1", data_path=tmp_path, observation_space=small, action_space=box(1))


def test_a_camera_only_trajectory_has_no_observation_vector(tmp_path):
    frames = {"eye": np.zeros((5, 2, 2, 3), dtype=np.uint8)}
    traj = Trajectory(np.arange(5.0) / 10.0, np.zeros((5, 0)), np.zeros((5, 1)), images=frames)
    demos = Demonstrations(trajectories=(traj,), observation_names=(), action_names=("yaw",), rate_hz=10.0)
    assert demos.cameras == {"eye": 10.0}  # default: trajectory 0's cameras at the control rate
    assert equal(from_minari(to_minari(demos, "eye-v0", data_path=tmp_path)), demos)
    with pytest.raises(DemonstrationError, match=r"observations has shape \(5, 0\); expected at least one column "
                                                 r"\(only a trajectory with images"):
        Trajectory(np.arange(5.0), np.zeros((5, 0)), np.zeros((5, 1)))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"trajectories": (make_stereo(0, name="a"), make_stereo(1, name="b", cameras=("left",)))},
         r"trajectory 1 \('b'\): carries images of cameras \['left'\] but cameras declares \['left', 'right'\]"),
        ({"trajectories": (make_stereo(0, name="a"),
                           Trajectory(np.arange(3.0), np.zeros((3, 4)), np.zeros((3, 1)), states=np.zeros((3, 4)),
                                      images={"left": np.zeros((3, 4, 6, 3), np.uint8),
                                              "right": np.zeros((3, 5, 6, 3), np.uint8)}))},
         r"trajectory 1 \(''\): images\['right'\] has frame shape \(5, 6, 3\) but earlier trajectories have "
         r"\(4, 6, 3\)"),
        ({"sensor_groups": {"cart": ("x",), "pole": ("theta", "theta_dot")}},
         r"sensor_groups cover \['x', 'theta', 'theta_dot'\]; expected observation_names"),
        ({"sensor_groups": {"cart": ("x", "x_dot"), "left": ("theta", "theta_dot")}},
         r"cameras names 'left', which is also a sensor group"),
        ({"cameras": {"left": 60.0, "right": 0.0}}, r"cameras\['right'\] is 0.0; expected a finite number > 0"),
        ({"env_id": "lab/Other-v0"}, r"env_spec\['id'\] is 'lab/Stereo-v0' but env_id is 'lab/Other-v0'"),
        ({"env_spec": {"id": "x-v0", "kwargs": {"f": np.float32(1.0)}}}, r"env_spec is not JSON"),
    ],
)
def test_demonstrations_check_cameras_groups_and_spec(change, message):
    with pytest.raises(DemonstrationError, match=message):
        make_stereo_demos(**change)


def test_npz_names_a_missing_camera_array_and_reads_version_1_files(tmp_path):
    saved = save_npz(make_stereo_demos(), tmp_path / "stereo.npz")
    with np.load(saved) as npz:
        contents = {k: npz[k] for k in npz.files if k != "traj_1/images/right"}
    np.savez(saved, **contents)
    with pytest.raises(DemonstrationError, match=re.escape(str(saved)) + r".*trajectory 1 \('b'\): missing array "
                                                 r"'traj_1/images/right'"):
        load_npz(saved)

    # A version 1 file, as the lab wrote them before cameras were named: one image array.
    import json

    old = make_trajectory(0, n=5, name="old")
    header = {"format": "lab.data.Demonstrations", "version": 1, "observation_names": ["x", "x_dot", "theta",
              "theta_dot"], "action_names": ["F"], "state_names": [], "units": {}, "rate_hz": 60.0,
              "env_id": "", "source": "", "n_trajectories": 1,
              "trajectories": [{"name": "old", "info": {}, "fields": ["t", "observations", "actions", "images"]}]}
    frames = np.arange(5 * 2 * 2 * 3, dtype=np.uint8).reshape(5, 2, 2, 3)
    v1 = tmp_path / "v1.npz"
    np.savez(v1, meta=np.array(json.dumps(header)), **{"traj_0/t": old.t, "traj_0/observations": old.observations,
                                                      "traj_0/actions": old.actions, "traj_0/images": frames})
    demos = load_npz(v1)
    assert demos.cameras == {"camera": 60.0} and demos[0].images["camera"].tobytes() == frames.tobytes()


def test_equal_sees_a_single_changed_pixel():
    demos = make_stereo_demos()
    images = {c: f.copy() for c, f in demos[1].images.items()}
    images["right"][3, 1, 2, 0] ^= 1
    other = make_stereo_demos(demos[0], Trajectory(demos[1].t, demos[1].observations, demos[1].actions,
                                                   states=demos[1].states, info=demos[1].info, name="b",
                                                   images=images))
    assert equal(demos, make_stereo_demos()) and not equal(other, demos)
    assert demos.concatenate("images", camera="left").shape == (49, 4, 6, 3)
    with pytest.raises(ValueError, match=r"camera is None; these demonstrations carry images of \['left', 'right'\]"):
        demos.concatenate("images")
