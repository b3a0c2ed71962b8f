"""The moth arena (000 §4.2): the generated model is current; the eye's view is neither blank
nor constant, follows a turn and loses far trunks in the fog; forests are seeded; a trunk ends
the trial; the modelled moth's internal state matters and it flies through the forest."""

from __future__ import annotations

import math

import numpy as np
import pytest

import lab
from lab.domains.moth import constants as c
from lab.domains.moth.experts import hawkmoth
from lab.domains.moth.forest import plant
from lab.sim import load_model, model_folder
from tests.domains import model_generator


def test_the_committed_model_is_what_the_generator_writes():
    for name, data in model_generator("moth_arena").outputs().items():
        committed = (model_folder("moth_arena") / name).read_bytes()
        assert committed == data, f"models/moth_arena/{name} is stale: run python models/moth_arena/generate.py"


def test_forests_are_seeded_and_keep_their_gaps_inside_the_ring():
    a, b = plant(3), plant(3)
    assert np.array_equal(a.xy, b.xy) and np.array_equal(a.radius, b.radius)
    assert not np.array_equal(plant(4).xy, a.xy)
    centre = np.hypot(*a.xy.T)
    assert np.all(centre - a.radius >= c.FOREST_INNER_RADIUS) and np.all(centre + a.radius <= c.FOREST_OUTER_RADIUS)
    gaps = np.hypot(*(a.xy[:, None] - a.xy[None]).transpose(2, 0, 1)) - a.radius[:, None] - a.radius[None]
    assert gaps[~np.eye(len(a), dtype=bool)].min() >= c.TREE_MIN_GAP
    with pytest.raises(ValueError, match="only .* of 40 trunks fit in the ring 0.0-2.0 m"):
        plant(0, count=40, inner=0.0, outer=2.0)  # a small ring: the darts run out in 0.2 s, not 40


def test_the_task_plants_its_forest_in_the_model():
    env = lab.make("lab/MothFlight-v0", forest_seed=7).unwrapped
    forest = plant(7)
    geom = env.physics.model.geom("tree_010")
    assert np.allclose(geom.pos[:2], forest.xy[10]) and geom.size[0] == pytest.approx(forest.radius[10])


def _eye_frames(env, actions):
    obs, _ = env.reset(seed=0, options={"state": np.array([0.0, 0.0, 0.0, 0.0])})
    frames = [obs["eye"]]
    for a in actions:
        obs, *_ = env.step(np.array([a]))
        frames.append(obs["eye"])
    return frames


def test_the_view_is_not_blank_nor_constant_and_follows_a_turn():
    env = lab.make("lab/MothFlight-v0", forest_seed=1)
    straight = _eye_frames(env, [0.0] * 10)
    turning = _eye_frames(env, [c.TOP_YAW_RATE] * 10)
    first = straight[0].astype(float)
    assert first.std() > 10 and first.max() - first.min() > 60  # trunks against the fog, the ground
    assert np.abs(straight[-1].astype(float) - first).mean() > 0.5  # forward flight moves the view
    assert np.abs(turning[-1].astype(float) - straight[-1]).mean() > 5 * np.abs(straight[1].astype(float) - first).mean()


def _single_trunk_view(distance: float) -> np.ndarray:
    """The eye's upper half (the sky band) with one trunk ``distance`` m ahead and the rest far away."""
    from lab.domains.moth.forest import Forest

    env = lab.make("lab/MothFlight-v0").unwrapped
    xy = np.column_stack([1000.0 + np.arange(c.TREE_COUNT), np.full(c.TREE_COUNT, 1000.0)])
    xy[0] = (distance + 0.3, 0.0)
    env.task.set_forest(Forest(xy, np.full(c.TREE_COUNT, 0.3), np.full(c.TREE_COUNT, 0.1)))
    obs, _ = env.reset(seed=0, options={"state": np.zeros(4)})
    return obs["eye"][: c.EYE_FRAME[1] // 2].astype(float)


def test_fog_hides_far_trunks_and_leaves_near_ones_dark():
    near, middle, far = (_single_trunk_view(d) for d in (1.0, 0.5 * (c.FOG_START + c.FOG_END), c.FOG_END + 2.0))
    sky = far.mean(axis=(0, 2))
    assert sky.max() - sky.min() < 2  # past the fog's end: nothing but fog
    contrast = lambda view: sky.mean() - view.mean(axis=(0, 2)).min()  # noqa: E731
    assert contrast(near) > 100 and 10 < contrast(middle) < contrast(near)


def test_a_trunk_ends_the_trial():
    env = lab.make("lab/MothFlight-v0", forest_seed=2)
    forest = env.unwrapped.task.forest
    x, y = forest.xy[0]
    distance = forest.radius[0] + 0.5  # half a second from the trunk, heading at its centre
    start = np.array([x - distance, y, 0.0, 0.0])
    env.reset(seed=0, options={"state": start})
    for step in range(40):
        _, _, terminated, _, info = env.step(np.zeros(1))
        if terminated:
            break
    assert terminated and info["nearest_tree"] == 0 and info["tree_distance"] < c.MOTH_RADIUS
    assert step == pytest.approx((0.5 - c.MOTH_RADIUS) * c.CONTROL_RATE_HZ / c.FLIGHT_SPEED, abs=1.5)


@pytest.mark.parametrize("speed", [5.0, 20.0, 100.0])
def test_a_fast_flight_cannot_jump_a_trunk(speed):
    """Collisions are swept along each frame's straight path: at 20 and 100 m/s one frame is 1
    and 5 m, longer than a trunk is wide (at 5, 20 and 100 m/s, 2, 14 and 18 of 24 straight
    flights crossed a trunk without failing when only the frame's end was tested)."""
    env = lab.make("lab/MothFlight-v0", forest_seed=2, flight_speed=speed)
    forest = env.unwrapped.task.forest
    x, y = forest.xy[0]
    start = np.array([x - forest.radius[0] - 0.4, y, 0.0, 0.0])  # heading at the trunk's centre, 0.4 m off
    env.reset(seed=0, options={"state": start})
    _, _, terminated, _, info = env.step(np.zeros(1))  # one frame flies 0.25, 1 or 5 m
    frame = speed / c.CONTROL_RATE_HZ
    assert terminated == (frame > 0.4 - c.MOTH_RADIUS)
    if speed > 5.0:  # it flew past the trunk's centre: the end of the frame alone would have missed it
        assert info["position"][0] > x + forest.radius[0] + c.MOTH_RADIUS


def test_a_path_that_grazes_a_trunk_between_its_ends_is_a_collision():
    from lab.domains.moth.forest import Forest

    trunk = Forest(np.array([[3.0, 1.0]]), np.array([0.2]), np.array([0.1]))
    # Both ends 1 m clear, the middle 0.1 m inside the trunk; 0.3 m aside, 0.1 m clear; a point path.
    assert trunk.path_clearance([1.8, 1.1], [4.2, 1.1]) == pytest.approx(-0.1)
    assert trunk.nearest(1.8, 1.1)[1] > 1.0 and trunk.nearest(4.2, 1.1)[1] > 1.0
    assert trunk.path_clearance([1.8, 1.3], [4.2, 1.3]) == pytest.approx(0.1)
    assert trunk.path_clearance([1.8, 1.3], [1.8, 1.3]) == pytest.approx(trunk.nearest(1.8, 1.3)[1])


def test_the_moth_flies_at_the_fixed_speed_along_its_heading():
    env = lab.make("lab/MothFlight-v0", forest_seed=1)
    env.reset(seed=0, options={"state": np.array([0.0, 0.0, 0.5, 0.0])})
    for _ in range(4):
        _, _, _, _, info = env.step(np.zeros(1))
    assert np.allclose(info["position"], 4 * env.unwrapped.dt * c.FLIGHT_SPEED * np.array([math.cos(0.5), math.sin(0.5)]))
    for _ in range(20):
        _, _, _, _, info = env.step(np.array([1.0]))
    assert info["state"][3] == pytest.approx(1.0, rel=0.01)  # a held command settles at its rate


def _recorded_views(steps: int, seed: int) -> list[np.ndarray]:
    env = lab.make("lab/MothFlight-v0", forest_seed=5)
    moth = hawkmoth(env, seed=seed)
    obs, _ = env.reset(seed=seed)
    frames = []
    for _ in range(steps):
        frames.append(obs)
        obs, *_ = env.step(moth.act(obs))
    return frames


def test_the_moths_internal_state_matters():
    history, other = _recorded_views(30, seed=1), _recorded_views(30, seed=2)
    env = lab.make("lab/MothFlight-v0")
    fresh, primed = hawkmoth(env, seed=9), hawkmoth(env, seed=9)
    for obs in other:  # a different past leaves the primed moth in another state
        primed.act(obs)
    fresh_rng, primed_rng = fresh.rng.bit_generator.state, primed.rng.bit_generator.state
    primed.rng.bit_generator.state = fresh_rng  # the same noise from here: only the state differs
    a = np.array([fresh.act(obs)[0] for obs in history])
    b = np.array([primed.act(obs)[0] for obs in history])
    assert np.abs(a - b).max() > 0.1
    again = hawkmoth(env, seed=9)
    assert np.array_equal(np.array([again.act(obs)[0] for obs in history]), a)  # and nothing else does
    assert fresh_rng != primed_rng


def test_the_moth_flies_through_the_forest_for_most_of_its_trials():
    # "Most trials" is measured on the full-scale records (experiments/moth.py counts every
    # attempt: 30 of 35 flew the full 30 s). Six trials cannot pin a rate near 14 % (these
    # forests give 3 full flights and two collisions in the last second), so this guards the
    # behaviour: half the trials complete, and the six fly most of their time.
    flown, reached = [], []
    for forest in (11, 12, 13):
        env = lab.make("lab/MothFlight-v0", forest_seed=forest)
        for seed in (0, 1):
            moth = hawkmoth(env, seed=seed)
            obs, _ = env.reset(seed=seed)
            for step in range(env.unwrapped.config.max_episode_steps):
                obs, _, terminated, _, info = env.step(moth.act(obs))
                reached.append(np.hypot(*info["position"]))
                if terminated:
                    break
            flown.append((step + 1) * env.unwrapped.dt)
        env.close()
    assert sum(f == pytest.approx(30.0) for f in flown) >= 3, flown
    assert sum(flown) >= 0.8 * 6 * 30.0, flown
    assert max(reached) > c.FOREST_INNER_RADIUS + 3  # among the trees, not circling in the clearing


def test_hiding_the_trunks_beyond_the_fog_leaves_the_eyes_frames_unchanged():
    from lab.sim import Renderer

    env = lab.make("lab/MothFlight-v0", forest_seed=4)
    moth = hawkmoth(env, seed=3)
    obs, _ = env.reset(seed=3)
    every_trunk = Renderer(env.unwrapped.physics.model, *c.EYE_FRAME, fog=True)  # draws all 300
    for step in range(60):
        obs, *_ = env.step(moth.act(obs))
        if step % 10 == 0:
            assert np.array_equal(obs["eye"], every_trunk.render(env.unwrapped.physics.data, c.EYE_CAMERA)), step
