"""The slotcar domain (000 §4.1): the generated model is current, the track is 14 m long, the
car stays in its slot under the expert and leaves it when driven too fast, the gyro reads the
body's yaw rate, the overhead camera's projection finds the car where a rendered frame shows
it, and replaying the expert's commands open loop drifts out of phase."""

from __future__ import annotations

import math

import numpy as np
import pytest

import lab
from lab.domains import make_expert
from lab.domains.slotcar import constants as c
from lab.domains.slotcar.experts import CAMERA_HEIGHT, CAMERA_WIDTH, plan_speed_profile, steady_command
from lab.domains.slotcar.physics import overhead_camera
from lab.sim import load_model, model_folder
from tests.domains import model_generator

QUIET = {"sensor_noise_std": {}, "actuator_noise_std": 0.0, "disturbance_std": {}}


def test_the_committed_model_is_what_the_generator_writes():
    import cv2

    for name, data in model_generator("slotcar").outputs().items():
        committed = (model_folder("slotcar") / name).read_bytes()
        if name.endswith(".png"):  # compare pixels: PNG bytes depend on the encoder's version
            decode = lambda raw: cv2.imdecode(np.frombuffer(raw, np.uint8), cv2.IMREAD_COLOR)  # noqa: E731
            assert np.array_equal(decode(committed), decode(data)), name
        else:
            assert committed == data, f"models/slotcar/{name} is stale: run python models/slotcar/generate.py"


def test_the_track_is_14_m_long_as_measured_on_the_compiled_slot():
    model = load_model("slotcar")
    walls = [i for i in range(model.ngeom) if model.geom_conaffinity[i] == 2]
    # Both walls together: the inner wall is as much shorter than the centreline as the outer is longer.
    centreline = sum(2 * model.geom_size[i, 1] for i in walls) / 2
    assert centreline == pytest.approx(c.TRACK_LENGTH, rel=0.01)
    assert c.TRACK.length == pytest.approx(c.TRACK_LENGTH, abs=1e-9)
    radii = sorted({abs(1 / k) for k in (s.curvature for s in c.TRACK.segments) if k})
    assert len(radii) >= 3, "curves of several radii"


def test_projection_onto_the_track_inverts_offsetting():
    s = np.linspace(0.0, c.TRACK.length, 400, endpoint=False)
    for lateral in (-0.01, 0.0, 0.02):
        found, off = c.TRACK.project(c.TRACK.offset_points(s, lateral))
        assert np.max(np.abs((found - s + 7) % c.TRACK.length - 7)) < 1e-9
        assert np.max(np.abs(off - lateral)) < 1e-9


def test_the_track_remembers_recent_projections_and_gives_the_same_floats():
    rng = np.random.default_rng(0)
    points = c.TRACK.offset_points(rng.uniform(0.0, c.TRACK.length, 30), 0.01) + rng.normal(0, 0.005, (30, 2))
    fresh = [c.TRACK._nearest(float(x), float(y)) for x, y in points]
    for _ in range(2):  # computed, then (for the last few) remembered
        assert [c.TRACK.nearest(float(x), float(y)) for x, y in points] == fresh
        assert [c.TRACK.nearest(float(x), float(y)) for x, y in points[::-1]] == fresh[::-1]


def test_the_expert_laps_for_two_minutes_without_deslotting():
    env = lab.make("slotcar", max_episode_steps=1200)
    expert = make_expert("slotcar", env)
    obs, info = env.reset(seed=3)
    expert.reset()
    for _ in range(1200):
        obs, _, terminated, truncated, info = env.step(expert.act(obs))
        assert not terminated, f"de-slotted at t = {info['time']:.1f} s, arc position {info['arc_position']:.2f} m"
    assert truncated and info["in_slot"]
    assert info["laps"] >= 15  # planned 6.1 s a lap: 19 in 120 s
    assert expert.profile.lap_time == pytest.approx(info["time"] / (info["progress"] / c.TRACK_LENGTH), rel=0.15)


def test_the_gyro_reads_the_car_bodys_yaw_rate():
    env = lab.make("slotcar", **QUIET, max_episode_steps=200)
    expert = make_expert("slotcar", env)
    obs, _ = env.reset(seed=0)
    gyro, truth = [], []
    for _ in range(150):
        obs, *_ = env.step(expert.act(obs))
        gyro.append(obs[2])
        truth.append(env.unwrapped.physics.yaw_rate())
    gyro, truth = np.array(gyro), np.array(truth)
    assert np.max(np.abs(truth)) > 3.0  # it went round curves
    # The IMU's frame tilts with the car's (small) roll and pitch; its z axis stays near the vertical.
    assert np.max(np.abs(gyro - truth)) < 0.03 * np.max(np.abs(truth)) + 0.02


def test_going_too_fast_into_a_curve_deslots_and_a_gentle_command_does_not():
    fast = lab.make("slotcar", **QUIET, max_episode_steps=100)
    fast.reset(seed=0)
    for k in range(100):
        *_, terminated, _, info = fast.step(np.array([c.COMMAND_MAX]))
        if terminated:
            break
    assert terminated and not info["in_slot"], "full supply into the chicane should throw the car out"
    assert info["arc_position"] < 5.0  # in the chicane or the first corner, not after a lap
    gentle = lab.make("slotcar", **QUIET, max_episode_steps=200)
    gentle.reset(seed=0)
    for _ in range(200):
        *_, terminated, _, info = gentle.step(np.array([steady_command(1.3)]))
        assert not terminated
    assert info["laps"] >= 1


def test_a_lifted_car_is_out_of_its_slot():
    env = lab.make("slotcar").unwrapped
    state = np.zeros(len(env.state_names))
    state[2] = 0.02  # 2 cm above the track: the 5 mm guide is out
    _, info = env.reset(seed=0, options={"state": state})
    assert not info["in_slot"] and env.physics.deslotted()


def test_the_projection_finds_the_marker_where_the_rendered_frame_shows_it():
    import cv2

    env = lab.make("slotcar", render_mode="rgb_array", render_width=CAMERA_WIDTH, render_height=CAMERA_HEIGHT)
    camera = overhead_camera(env, CAMERA_WIDTH, CAMERA_HEIGHT)
    rng = np.random.default_rng(0)
    for s in rng.uniform(0.0, c.TRACK.length, 4):
        x, y, heading = c.TRACK.pose(s)
        state = np.zeros(len(env.unwrapped.state_names))
        state[[0, 1, 3]] = x, y, heading
        env.reset(seed=0, options={"state": state})
        frame = env.render()
        hsv = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV)
        mask = cv2.inRange(hsv, (140, 120, 120), (160, 255, 255))  # the magenta roof marker
        moments = cv2.moments(mask, binaryImage=True)
        assert moments["m00"] > 5, "the marker is not in the frame"
        found = np.array([moments["m10"] / moments["m00"], moments["m01"] / moments["m00"]])
        projected = camera.pixels(env.unwrapped.physics.marker_position())
        # Pixel centres sit at +0.5 in OpenCV's moments of a mask.
        assert np.linalg.norm(found + 0.5 - projected) < 2.0, (s, found, projected)


def test_the_speed_profile_respects_the_limits_it_was_planned_under():
    profile = plan_speed_profile(c.TRACK, lateral_limit=4.0, top_speed=3.5)
    kappa = np.abs(c.TRACK.curvature(profile.positions))
    assert np.all(profile.speeds ** 2 * kappa <= 4.0 + 1e-6)
    assert profile.speeds.max() <= 3.5 + 1e-6 and profile.speeds.min() > 1.0
    ds = np.diff(np.append(profile.positions, c.TRACK.length))
    accel = (np.roll(profile.speeds, -1) ** 2 - profile.speeds ** 2) / (2 * ds)
    assert accel.max() <= 4.0 + 1e-6 and accel.min() >= -6.0 - 1e-6


def test_replaying_the_experts_commands_open_loop_drifts_out_of_phase():
    """000 Fig. 2B: the same commands, another draw of the imprecision, and the car is soon
    somewhere else on the lap (or off the track)."""
    steps = 600
    env = lab.make("slotcar", max_episode_steps=steps)
    expert = make_expert("slotcar", env)
    obs, info = env.reset(seed=0)
    commands, expert_progress = [], []
    for _ in range(steps):
        action = expert.act(obs)
        obs, *_, info = env.step(action)
        commands.append(info["executed_action"])
        expert_progress.append(info["progress"])
    replay = lab.make("slotcar", max_episode_steps=steps)
    _, info = replay.reset(seed=1)
    gaps = []
    for command, reference in zip(commands, expert_progress):
        *_, terminated, _, info = replay.step(command)
        gaps.append(abs(info["progress"] - reference))
        if terminated:
            break
    assert terminated or max(gaps) > 2.0, f"the replay stayed within {max(gaps):.2f} m of the expert"
