"""The arm-pole's cost: what 001's hour-long balancing run takes here, measured side by side.

- ``arm_pole_real_time_factor``: simulated seconds per wall second of the learned controller
  balancing (``lab/ArmPole-v0`` with its servo at every physics step and the fast vision, and
  ``PredictiveLQR`` learning and acting every control step), after a person's 30 s
  demonstration. ``detail`` has the projected wall time of the 3600 s run.
- ``arm_pole_controller_share``: the same steps with the recorded commands replayed through
  ``env.step`` (no learner) over the controller loop: the share of the wall time the arm, its
  servo and its vision take (the rest is the learner's).
"""

from __future__ import annotations

import time

import numpy as np

import lab
from lab.data import Trajectory
from lab.harness.bench import benchmark, side_by_side

HOUR_S = 3600.0


@benchmark("arm-pole-hour", "simulated s per wall s of the arm-pole's learned controller (001's hour-long run), and "
                            "the arm's own share of it (recorded commands replayed through env.step)")
def arm_pole_hour(quick: bool) -> dict:
    from lab.domains.arm_pole import person
    from lab.domains.arm_pole.vision import pole_coordinates
    from lab.learners.lqr.predictive import PredictiveLQR

    seconds, repeats = (2.0, 1) if quick else (30.0, 5)
    env = lab.make("lab/ArmPole-v0", episode_seconds=max(seconds, 30.0))
    base = env.unwrapped
    length = base.config.pole_length

    def coordinates(observation):
        x, y, tx, ty = pole_coordinates(observation, length)
        return np.array([x, tx, y, ty])

    demonstrator, rows, commands = person(env, seed=0), [], []
    observation, _ = env.reset(seed=0)
    demonstrator.reset()
    for _ in range(int(30 * 60)):
        rows.append(coordinates(observation))
        action = demonstrator.act(observation)
        observation, _, _, _, info = env.step(action)
        commands.append(info["executed_action"])
        demonstrator.observe(info["executed_action"])
    steps = int(seconds * 60)

    def learner():
        policy = PredictiveLQR(n_axes=2, dt=base.dt, delay=base.task.delay_frames, Q=np.diag([10.0, 0.0, 50.0, 0.0]), R=0.01,
                               action_limit=20.0)
        return policy.fit(Trajectory(t=np.arange(len(rows)) * base.dt, observations=np.array(rows),
                                     actions=np.array(commands)))

    replayed: list[np.ndarray] = []

    def controller() -> float:
        policy = learner()
        observation, _ = env.reset(seed=1)
        policy.reset()
        replayed.clear()
        t0 = time.perf_counter()
        for _ in range(steps):
            action = policy.act(coordinates(observation))
            observation, _, _, _, info = env.step(action)
            policy.observe(info["executed_action"])
            replayed.append(action)
        return time.perf_counter() - t0

    def replay() -> float:
        actions = list(replayed) or [np.zeros(2)] * steps
        env.reset(seed=1)
        t0 = time.perf_counter()
        for action in actions:
            env.step(action)
        return time.perf_counter() - t0

    times = side_by_side({"controller": controller, "replay": replay}, repeats=repeats, warmup=1, self_timed=True)["times_s"]
    env.close()
    factors = [seconds / t for t in times["controller"]]
    shares = [r / c for r, c in zip(times["replay"], times["controller"])]

    def entry(values, target, note):
        return {"value": float(np.median(values)), "min": float(min(values)), "max": float(max(values)),
                "target": target, "unit": "ratio", "note": note}

    factor = float(np.median(factors))
    return {
        "headline": {
            "arm_pole_real_time_factor": entry(factors, "> 1", f"{factor:.2f} simulated s per wall s: 001's hour takes "
                                                               f"{HOUR_S / factor / 60:.1f} min here"),
            "arm_pole_controller_share": entry(shares, "< 1", "the arm, servo and vision's share of the loop's wall time"),
        },
        "detail": {"simulated_seconds": seconds, "repeats": repeats, "hour_wall_s": HOUR_S / factor},
    }
