"""Property-based fuzzing of what users hand the lab (Hypothesis): env configs, actions,
demonstration files and learner inputs. Each input is either refused with a one-line error of
the lab's own kinds that names what is wrong, or accepted with a valid result; never a silent
change of meaning (a noise setting that turns into no noise, a learner corrupted by a sample),
never a crash from deep inside a library."""

from __future__ import annotations

import copy
import io
import json
import math
import re
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import lab
from lab.data import DemonstrationError, load_npz, save_npz
from lab.learners.rfwr import RFWR

ENV_ID = "lab/CartPole-v0"
BASE = lab.make(ENV_ID).unwrapped

numbers = (st.floats(allow_nan=True, allow_infinity=True) | st.integers(-10, 10**6)
           | st.sampled_from([0, 0.0, -0.0, 1e-300, 1e300, -1e-9]))
junk = st.none() | st.booleans() | st.text(max_size=4) | st.lists(numbers, max_size=3)
# Fields that must not be negative where a config accepts them (noise, delays, spreads).
NON_NEGATIVE = ("actuator_noise_std", "observation_delay", "initial_angle_spread", "vision_delay", "pixel_noise",
                "torque_noise", "mass_error", "start_heading_spread")


def config_overrides(env_id: str):
    """One or two of the env's config fields set to a number, a junk value, or (for the noise
    mappings) a mapping over its own sensors and joints, or a string for its string fields."""
    import dataclasses

    base = lab.make(env_id).unwrapped
    joints = list(base.physics.simulation.joint_names)
    fields = {}
    for f in dataclasses.fields(base.config):
        if f.name == "sensor_noise_std":
            sensors = list(base.observation_sensors)  # the moth has none: its names are then any text
            fields[f.name] = st.dictionaries(st.sampled_from(sensors) if sensors else st.text(min_size=1, max_size=5),
                                             numbers | junk, max_size=2) | numbers
        elif f.name == "disturbance_std":
            fields[f.name] = st.dictionaries(st.sampled_from(joints), numbers | junk, max_size=2) | numbers
        elif isinstance(getattr(base.config, f.name), str):
            fields[f.name] = st.text(max_size=6) | st.just(getattr(base.config, f.name)) | numbers
        else:
            fields[f.name] = numbers | junk
    return st.lists(st.sampled_from(sorted(fields)), min_size=1, max_size=2, unique=True).flatmap(
        lambda names: st.fixed_dictionaries({name: fields[name] for name in names}))


def _valid_number(value, *, positive: bool) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            and (value > 0 or (not positive and value == 0)))


def _finite(observation) -> bool:
    parts = observation.values() if isinstance(observation, dict) else [observation]
    return all(np.all(np.isfinite(np.asarray(p, dtype=np.float64))) for p in parts)


@pytest.mark.parametrize("env_id", lab.list_envs())
def test_env_config_is_refused_naming_the_field_or_builds_an_env_that_steps(env_id):
    """Every registered domain's config (issue 37: only the cart-pole's was fuzzed): refused
    at make with one line naming the field, or an env whose reset and steps give finite
    observations inside its space, or a divergence that names the setting to blame."""
    from hypothesis import settings

    from lab.sim import SimulationError

    @settings(max_examples=40, deadline=None)
    @given(config_overrides(env_id))
    def check(overrides):
        try:
            env = lab.make(env_id, **overrides)
        except (ValueError, TypeError) as error:  # the lab's config errors, one line, naming the field
            message = str(error)
            assert "\n" not in message
            assert any(name in message for name in overrides), message
            return
        # Accepted: then every given number was a meaningful one (no silent "noise off" for -1 or NaN).
        for name, value in overrides.items():
            if name in ("sensor_noise_std", "disturbance_std"):
                assert all(_valid_number(v, positive=False) for v in value.values()), (name, value)
            elif name in NON_NEGATIVE:
                assert _valid_number(value, positive=False), (name, value)
            elif isinstance(value, float):
                assert math.isfinite(value), (name, value)
        try:
            observation, _ = env.reset(seed=0)
            assert _finite(observation) and env.observation_space.contains(observation)
            for _ in range(3):
                observation, reward, terminated, _, _ = env.step(np.zeros(env.action_space.shape))
                assert _finite(observation) and env.observation_space.contains(observation) and math.isfinite(reward)
                if terminated:
                    break
        except SimulationError as error:  # a diverging setting is named
            assert "most likely to blame" in str(error) and any(name in str(error) for name in overrides), error
        except ValueError as error:  # a start the accepted settings cannot give (e.g. a blob out of view)
            assert "\n" not in str(error), error
        finally:
            env.close()

    check()


ENV = lab.make(ENV_ID)
ENV.reset(seed=0)


@given(st.one_of(
    st.lists(numbers, min_size=0, max_size=3),
    numbers,
    st.lists(st.lists(st.floats(-10, 10), min_size=1, max_size=2), min_size=1, max_size=2),
))
def test_action_is_refused_naming_it_or_executed_within_limits(action):
    try:
        array = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        return
    try:
        _, _, _, _, info = ENV.step(array)
    except ValueError as error:
        assert "action" in str(error) and "\n" not in str(error)
        return
    executed = info["executed_action"]
    assert np.all(np.isfinite(executed))
    assert np.all(executed >= ENV.action_space.low) and np.all(executed <= ENV.action_space.high)
    assert np.all(np.isfinite(array)) and array.size == 1


# ------------------------------------------------------------------ demonstration files

def _saved_demo() -> tuple[Path, dict[str, np.ndarray]]:
    from lab.domains import make_expert
    from lab.rollout import demonstrations_from, rollout

    env = lab.make(ENV_ID, max_episode_steps=40)
    expert = make_expert(ENV_ID, env)
    trajectories = [rollout(env, expert, steps=40, seed=i, name=f"d{i}") for i in range(2)]
    path = Path(tempfile.mkdtemp(prefix="lab-fuzz-demo-")) / "d.npz"
    save_npz(demonstrations_from(env, trajectories, source="expert:lqr"), path)
    with np.load(path, allow_pickle=False) as npz:
        return path, {key: npz[key] for key in npz.files}


DEMO_PATH, DEMO_ARRAYS = _saved_demo()
ARRAY_KEYS = sorted(k for k in DEMO_ARRAYS if DEMO_ARRAYS[k].dtype.kind == "f")
META_KEYS = sorted(k for k in DEMO_ARRAYS if DEMO_ARRAYS[k].dtype.kind == "U")


@st.composite
def demo_mutations(draw):
    """A saved file changed in one way that breaks it: an array's dtype, shape, a NaN, its time
    axis (a gap, a wrong rate, a step back), a missing entry, damaged metadata, or not a zip."""
    kind = draw(st.sampled_from(["dtype", "shape", "nan", "time_gap", "time_rate", "time_back", "drop", "meta",
                                 "bytes"]))
    arrays = {k: v.copy() for k, v in DEMO_ARRAYS.items()}
    key = draw(st.sampled_from(ARRAY_KEYS))
    times = [k for k in ARRAY_KEYS if k.endswith("/t") or k.endswith("_t") or k.split("/")[-1] == "t"]
    if kind == "dtype":
        arrays[key] = arrays[key].astype(draw(st.sampled_from([np.float32, np.int64, np.complex128])))
    elif kind == "shape":
        arrays[key] = arrays[key][: draw(st.integers(0, max(len(arrays[key]) - 1, 0)))]
    elif kind == "nan":
        flat = arrays[key].reshape(-1)
        flat[draw(st.integers(0, flat.size - 1))] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    elif kind in ("time_gap", "time_rate", "time_back") and times:
        t = arrays[draw(st.sampled_from(times))]
        k = draw(st.integers(1, len(t) - 1))
        if kind == "time_gap":
            t[k:] += draw(st.sampled_from([100.0, 0.5, 2.0 / 50]))
        elif kind == "time_rate":
            t *= draw(st.sampled_from([10.0, 0.1, 2.0]))
        else:
            t[k] = t[k - 1]
    elif kind == "drop":
        del arrays[draw(st.sampled_from(sorted(arrays)))]
    elif kind == "meta":
        meta_key = draw(st.sampled_from(META_KEYS))
        text = str(arrays[meta_key][()])
        cut = draw(st.integers(0, len(text)))
        arrays[meta_key] = np.array(draw(st.sampled_from([text[:cut], text[:cut] + "}", "[]", "null", '{"a": 1}'])))
    else:
        cut = draw(st.integers(0, 10**6))
        return kind, (cut, draw(st.sampled_from(["truncated", "text", "padded"])))
    return kind, arrays


def _file_bytes(kind, payload) -> bytes:
    buffer = io.BytesIO()
    if kind != "bytes":
        np.savez(buffer, **payload)
        return buffer.getvalue()
    np.savez(buffer, **DEMO_ARRAYS)
    raw, (cut, how) = buffer.getvalue(), payload
    cut %= len(raw)
    return {"truncated": raw[:cut], "text": b"hello, world\n" * 4, "padded": raw[:cut] + b"\x00" * 7}[how]


@given(demo_mutations())
def test_damaged_demonstration_file_is_refused_with_one_line_naming_the_file(mutation):
    kind, payload = mutation
    path = DEMO_PATH.with_name(f"damaged-{kind}.npz")
    path.write_bytes(_file_bytes(kind, payload))
    try:
        demos = load_npz(path)
    except DemonstrationError as error:
        assert "\n" not in str(error)
        assert str(path) in str(error), str(error)  # the file, as the docstring promises
        return
    # Loaded: then it holds exactly what the file holds (a float32 or integer array read as
    # float64 is the file's content; nothing dropped, reordered or reinterpreted).
    assert kind == "dtype", kind  # every other mutation breaks the file
    for i, traj in enumerate(demos.trajectories):
        for name in ("t", "observations", "actions", "states"):
            stored = payload.get(f"traj_{i}/{name}")
            if stored is not None:
                assert stored.dtype.kind in "fi"
                np.testing.assert_array_equal(getattr(traj, name), stored.astype(np.float64))


# ------------------------------------------------------------------ learner inputs

def _learned_rfwr() -> RFWR:
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (200, 2))
    model = RFWR(2, 1, init_D=10.0)
    model.update_batch(X, np.sin(X[:, :1] * 2))
    return model


RFWR_MODEL = _learned_rfwr()


def _valid_sample(value, size: int) -> bool:
    """Whether ``value`` is what RFWR.update takes: ``size`` finite numbers within ±SAMPLE_BOUND
    (a scalar when ``size`` is 1), booleans not among them."""
    from lab.learners.rfwr.constants import SAMPLE_BOUND

    entries = value if isinstance(value, list) else [value]
    if len(entries) != size or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in entries):
        return False
    return all(math.isfinite(v) and abs(v) <= SAMPLE_BOUND for v in entries)
samples = st.lists(numbers, min_size=0, max_size=3) | numbers | junk


@given(samples, samples)
def test_rfwr_update_is_refused_leaving_the_model_unchanged_or_keeps_it_finite(x, y):
    model = copy.deepcopy(RFWR_MODEL)
    before = model.fields.rows[: model.n_fields].copy()
    try:
        model.update(x, y)
    except ValueError as error:
        # The message names the argument that is wrong, x being checked first: "x must ...",
        # "x[1] is nan", "y must be numeric".
        bad = "y" if _valid_sample(x, 2) else "x"
        assert "\n" not in str(error) and re.match(rf"{bad}( |\[)", str(error)), (bad, str(error))
        np.testing.assert_array_equal(model.fields.rows[: model.n_fields], before)  # nothing learned
        return
    assert _valid_sample(x, 2) and _valid_sample(y, 1), (x, y)  # accepted: then both were valid
    assert np.all(np.isfinite(model.fields.rows[: model.n_fields]))
    assert np.all(np.isfinite(model.predict(np.zeros(2))))


@st.composite
def demonstration_data(draw):
    """Demonstrations a user might hand a policy learner: a seeded random walk (observations a
    noisy linear function of it, actions a noisy feedback), then one damage or none."""
    seed, T, d_obs, d_act = draw(st.integers(0, 10**6)), draw(st.integers(0, 150)), draw(st.integers(1, 3)), \
        draw(st.integers(1, 2))
    n_traj = draw(st.integers(1, 2))
    damage = draw(st.sampled_from(["none", "none", "nan", "inf", "huge", "tiny", "constant_actions", "one_step"]))
    rng = np.random.default_rng(seed)
    trajectories = []
    for _ in range(n_traj):
        n = 1 if damage == "one_step" else T
        state = np.cumsum(rng.normal(0, 0.1, (n, d_obs)), axis=0)
        obs = state + rng.normal(0, 0.01, (n, d_obs))
        act = -0.5 * state[:, :d_act] + rng.normal(0, 0.1, (n, d_act))
        if n and damage in ("nan", "inf"):
            obs[rng.integers(n), rng.integers(d_obs)] = np.nan if damage == "nan" else np.inf
        elif damage == "huge":
            obs, act = obs * 1e200, act * 1e200
        elif damage == "tiny":
            obs, act = obs * 1e-200, act * 1e-200
        elif damage == "constant_actions":
            act = np.ones_like(act)
        trajectories.append((obs, act))
    return damage, trajectories


@pytest.mark.parametrize("name", ["ridge", "kernel", "n4sid", "hsepsr"])
def test_policy_learner_refuses_bad_demonstrations_naming_them_or_acts_finitely(name):
    """Issue 37: the fuzzing covered RFWR's inputs; the policy learners' too. Each is refused
    with one line, or fitted into a policy whose actions on the data's observations are finite."""
    from hypothesis import HealthCheck, settings

    from lab.data import Trajectory
    from lab.learners.policy_id.registry import make_policy_learner

    @settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(demonstration_data())
    def check(data):
        damage, pairs = data
        try:
            demos = [Trajectory(t=np.arange(len(o)) / 50.0, observations=o, actions=a, name=f"d{i}")
                     for i, (o, a) in enumerate(pairs)]
            learner = make_policy_learner(name, seed=0).fit(demos)
        except (ValueError, DemonstrationError) as error:
            assert "\n" not in str(error), error
            return
        assert damage not in ("nan", "inf"), f"{name} fitted demonstrations holding {damage}"
        learner.reset()
        for observation in pairs[0][0][:20]:
            action = learner.act(observation)
            assert action.shape == (pairs[0][1].shape[1],) and np.all(np.isfinite(action)), (damage, action)

    check()
