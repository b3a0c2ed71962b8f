"""Env-layer benchmarks: the lab's Gymnasium envs against bare MuJoCo, dm_control and a bare
``mujoco.Renderer``, measured side by side (candidates interleaved A, B, A, B ...; median, min
and max of the per-repeat times).

- ``env_step_ratio_raw[<env id>]``: time per control step through the Gymnasium API (the env as
  ``lab.make(env_id)`` gives it: time limit, order enforcing, its default sensors, noise
  wrappers and delay) over ``n_substeps`` bare ``mujoco.mj_step`` calls, one by one from
  Python, on the same ``MjModel`` (a fresh ``MjData``), the command written into ``ctrl`` once
  per control step (at every physics step where the task's servo sets it so: the arm-pole's, its
  controls recorded from the env's own trajectory). Both follow the same actions from the same initial states; resets are not
  timed. ``detail`` also has the ratio over one ``mj_step(model, data, nstep=n_substeps)``
  call per control step (the fastest bare loop) and over the env without its wrappers.
- ``env_step_ratio_dm_control``: wall time per simulated second of ``lab/CartPole-v0`` over
  dm_control's ``suite.load("cartpole", "balance")`` (its 100 Hz control step), same kind of
  small random actions.
- ``render_ratio_raw[<env id>:render]`` and ``render_ratio_raw[<env id>:camera=<name>]``:
  frames per second of the env's ``render()``, and of a camera observation channel, over a
  bare ``mujoco.Renderer`` of the same model, camera and frame size with the same scene flags
  (the lab renders without shadows and reflections). ``render()`` is timed against
  ``update_scene`` + ``render`` on the same state. No registered task declares a camera, so
  the channels are measured on the task with a ``Camera`` channel added (as
  ``tests/test_channels.py`` builds one); the channel delivers a frame per control step
  through ``env.step``, so the bare candidate steps the physics as well (``n_substeps``
  ``mj_step`` calls, then ``update_scene`` + ``render``). Rendering is off-screen through
  ``MUJOCO_GL`` as ``lab.sim`` chooses it (EGL, else OSMesa; a value set by the user wins):
  ``detail`` names the backend in effect.

Every result has a ``headline`` entry per metric: ``value``, ``min`` and ``max`` of the paired
per-repeat ratio (each repeat runs the candidates back to back), a target and a note.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable, Mapping

import lab.sim  # noqa: F401  (chooses MUJOCO_GL before mujoco is imported)

import mujoco
import numpy as np

import lab
from lab.envs import Camera
from lab.sim import Renderer
from lab.harness.bench import benchmark, side_by_side

CONTROL_STEPS_TARGET = "<= 1.5"
# A task whose own servo runs at every physics step does real work the bare loop does not (the
# arm's: its model's dynamics terms and its law, 10 times per control step): issue 35's target.
SERVO_STEPS_TARGET = "<= 4"
DM_CONTROL_TARGET = "<= 0.33"
RENDER_TARGET = ">= 0.9"


def interleaved(candidates: Mapping[str, Callable[[], float]], *, repeats: int, warmup: int = 1) -> dict[str, list[float]]:
    """Each candidate's times over ``repeats`` interleaved rounds (A, B, A, B ...); each call
    returns the seconds it measured itself (so untimed set-up, e.g. resets, stays out)."""
    return side_by_side(candidates, repeats=repeats, warmup=warmup, self_timed=True)["times_s"]


def timed_steps(env, actions, seed: int = 0) -> float:
    """Seconds ``env.step`` takes over ``actions`` from ``reset(seed=seed)`` (the reset untimed)."""
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    return time.perf_counter() - t0


def summary(times: dict[str, list[float]], per: float) -> dict[str, dict[str, float]]:
    """Median, min and max of each candidate's times, divided by ``per`` (units of work)."""
    return {name: {"median": statistics.median(t) / per, "min": min(t) / per, "max": max(t) / per}
            for name, t in times.items()}


def ratio_entry(times: dict[str, list[float]], numerator: str, denominator: str, *, invert: bool = False) -> dict:
    """Median, min and max over the repeats of the paired ratio numerator / denominator (each
    repeat's two runs were taken back to back), or of its inverse (a ratio of rates)."""
    values = [a / b for a, b in zip(times[numerator], times[denominator])]
    if invert:
        values = [1.0 / v for v in values]
    return {"value": statistics.median(values), "min": min(values), "max": max(values)}


def _headline(entry: dict, target: str | None, note: str) -> dict:
    return {**{k: float(v) for k, v in entry.items()}, "target": target, "unit": "ratio", "note": note}


# ------------------------------------------------------------------ env steps vs bare mj_step
def _env_vs_raw(env_id: str, *, episodes: int, steps: int, repeats: int, config: dict | None = None) -> dict:
    env = lab.make(env_id, **(config or {}))
    base = env.unwrapped
    physics = base.physics.simulation
    model, n = physics.model, physics.n_substeps
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    low, high = base.action_space.low, base.action_space.high
    actions = rng.uniform(low, high, size=(episodes, steps, *base.action_space.shape)) * 0.2
    starts, controls = [], []
    servo = getattr(base.task, "servo", None)  # a task with a command path of its own (the arm-pole's)
    for ep in range(episodes):  # each episode's initial state and actuator commands, for the bare loop
        env.reset(seed=ep)
        starts.append((physics.data.qpos.copy(), physics.data.qvel.copy(), physics.data.act.copy()))
        controls.append(_physics_step_controls(env, servo, actions[ep], n))
    home = model.key("home").id

    def through(e):
        def run() -> float:
            total = 0.0
            for ep in range(episodes):
                e.reset(seed=ep)
                acts = actions[ep]
                t0 = time.perf_counter()
                for a in acts:
                    e.step(a)
                total += time.perf_counter() - t0
            return total
        return run

    def start(ep):
        mujoco.mj_resetDataKeyframe(model, data, home)
        data.qpos[:], data.qvel[:], data.act[:] = starts[ep]  # act: actuator states (the arm's 10 ms lag)

    def bare(one_call: bool) -> Callable[[], float]:
        """The same control steps by bare mj_step: n calls each, or one mj_step(nstep=n) call.
        Where the task's own command path sets ``ctrl`` at every physics step, each physics
        step's recorded ``ctrl`` is written before it (and ``one_call`` cannot apply: the same)."""
        def run() -> float:
            total = 0.0
            for ep in range(episodes):
                start(ep)
                acts = controls[ep]
                ctrl = data.ctrl
                t0 = time.perf_counter()
                if servo is not None:
                    for step in acts:
                        for c in step:
                            ctrl[:] = c
                            mujoco.mj_step(model, data)
                else:
                    for step in acts:
                        ctrl[:] = step[0]
                        if one_call:
                            mujoco.mj_step(model, data, n)
                        else:
                            for _ in range(n):
                                mujoco.mj_step(model, data)
                total += time.perf_counter() - t0
            return total
        return run

    raw, raw_nstep = bare(False), bare(True)

    times = interleaved({"raw": raw, "gym": through(env), "raw_nstep": raw_nstep, "unwrapped": through(base)},
                        repeats=repeats)
    env.close()
    control_steps = episodes * steps
    return {
        "times": times,
        "per_control_step_s": summary(times, control_steps),
        "n_substeps": n,
        "control_steps_per_repeat": control_steps,
        "ratio": ratio_entry(times, "gym", "raw"),
        "ratio_over_raw_nstep": ratio_entry(times, "gym", "raw_nstep"),
        "ratio_unwrapped_over_raw": ratio_entry(times, "unwrapped", "raw"),
        "wrappers": str(env),
        "target": _step_target(base),
    }


def _physics_step_controls(env, servo, actions: np.ndarray, n: int) -> np.ndarray:
    """``ctrl`` at each physics step of ``env`` following ``actions``: (steps, n, nu). The
    action itself, held for the control step, unless the task has a servo of its own (the
    arm-pole's sets ``ctrl`` at every physics step): then its ``drive`` is replayed for the record
    as a Python loop of ``torques`` and ``mj_step``, which is ``drive`` bit for bit
    (tests/domains/test_arm_pole.py), so the bare loop follows the env's very trajectory."""
    data = env.unwrapped.physics.data
    if servo is None:
        rows = []
        for a in actions:
            env.step(a)
            rows.append(np.repeat(data.ctrl.copy()[None], n, axis=0))
        return np.array(rows)
    step_rows: list[np.ndarray] = []

    def drive(model, data, acceleration, noise):
        for row in noise:
            data.ctrl[:] = servo.torques(data.qpos, data.qvel, acceleration) + row
            step_rows.append(data.ctrl.copy())
            mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)

    servo.drive = drive  # the instance attribute shadows the compiled method for the record only
    try:
        rows = []
        for a in actions:
            step_rows.clear()
            env.step(a)
            rows.append(np.array(step_rows))
        return np.array(rows)
    finally:
        del servo.drive


def _step_target(base) -> str | None:
    """The env-step ratio's target for a task: none where the task renders a camera observation
    every step (rendering is what it costs; ``render_ratio_raw`` measures that against a bare
    renderer), the servo's where it has one, else the generic one."""
    if base.observation_cameras:
        return None
    return SERVO_STEPS_TARGET if getattr(base.task, "servo", None) is not None else CONTROL_STEPS_TARGET


def noisy(env_id: str) -> dict:
    """Sensor noise on every observation sensor and 1 % actuator noise (a wrappers' worst case)."""
    base = lab.make(env_id).unwrapped
    half_range = float(np.max(base.action_space.high - base.action_space.low)) / 2
    return {"sensor_noise_std": {s: 0.01 for s in base.observation_sensors}, "actuator_noise_std": 0.01 * half_range}


@benchmark("env-step", "lab envs through the Gymnasium API vs the same number of bare mujoco.mj_step calls, "
                       "and lab/CartPole-v0 vs dm_control cartpole balance per simulated second")
def env_step(quick: bool) -> dict:
    episodes, steps, repeats = (1, 10, 3) if quick else (5, 200, 15)  # quick: the code path, not a number
    headline, detail = {}, {}
    for env_id in lab.list_envs():
        result = _env_vs_raw(env_id, episodes=episodes, steps=steps, repeats=repeats)
        detail[env_id] = result
        per = result["per_control_step_s"]
        headline[f"env_step_ratio_raw[{env_id}]"] = _headline(
            result["ratio"], result["target"],
            f"{per['gym']['median'] * 1e6:.1f} us per control step vs {per['raw']['median'] * 1e6:.1f} us for "
            f"{result['n_substeps']} bare mj_step calls ({result['ratio_over_raw_nstep']['value']:.2f}x one "
            f"mj_step(nstep={result['n_substeps']}) call)")
        detail[f"{env_id} noisy"] = _env_vs_raw(env_id, episodes=episodes, steps=steps, repeats=repeats,
                                                config=noisy(env_id))
    dm = _lab_vs_dm_control(quick)
    detail["dm_control"] = dm
    headline["env_step_ratio_dm_control"] = _headline(
        dm["ratio"], DM_CONTROL_TARGET,
        f"lab/CartPole-v0 {dm['per_simulated_s']['lab']['median'] * 1e3:.2f} ms per simulated s vs dm_control "
        f"cartpole balance {dm['per_simulated_s']['dm_control']['median'] * 1e3:.2f} ms")
    return {"headline": headline, "detail": detail}


def _lab_vs_dm_control(quick: bool) -> dict:
    from dm_control import suite

    simulated = 1.0 if quick else 10.0  # seconds per repeat, per candidate
    repeats = 5 if quick else 15
    env = lab.make("lab/CartPole-v0")
    lab_dt = env.unwrapped.dt
    dm = suite.load("cartpole", "balance", task_kwargs={"random": 0})
    dm_dt = dm.control_timestep()
    n_lab, n_dm = int(round(simulated / lab_dt)), int(round(simulated / dm_dt))
    rng = np.random.default_rng(0)
    lab_actions = rng.uniform(-1, 1, size=(n_lab, 1)) * 0.2 * env.unwrapped.action_space.high
    dm_actions = rng.uniform(-1, 1, size=(n_dm, 1)) * 0.2  # dm_control's action is in [-1, 1]

    def run_lab() -> float:
        return timed_steps(env, lab_actions)

    def run_dm() -> float:
        dm.reset()
        t0 = time.perf_counter()
        for a in dm_actions:
            dm.step(a)
        return time.perf_counter() - t0

    times = interleaved({"lab": run_lab, "dm_control": run_dm}, repeats=repeats)
    env.close()
    return {
        "times": times,
        "per_simulated_s": summary(times, simulated),
        "simulated_s_per_repeat": simulated,
        "control_dt_s": {"lab": lab_dt, "dm_control": dm_dt},
        "ratio": ratio_entry(times, "lab", "dm_control"),
    }


# ------------------------------------------------------------------ rendering vs bare Renderer
def _bare_renderer(model, width: int, height: int, like) -> mujoco.Renderer:
    """A bare ``mujoco.Renderer`` with the scene flags of the lab renderer ``like``."""
    bare = mujoco.Renderer(model, height=height, width=width)
    bare.scene.flags[:] = like.scene_flags
    return bare


def _render_vs_bare(env_id: str, *, frames: int, repeats: int, size: tuple[int, int] | None = None) -> dict:
    env = lab.make(env_id, render_mode="rgb_array",
                   **({"render_width": size[0], "render_height": size[1]} if size else {}))
    base = env.unwrapped
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(base.action_space.shape))
    first = env.render()  # opens the lab renderer
    model, data = base.physics.model, base.physics.data
    names = base.physics.simulation.camera_names
    camera = base.config.render_camera or (names[0] if names else -1)  # as render()
    with Renderer(model, base.config.render_width, base.config.render_height) as like:  # render()'s settings
        bare = _bare_renderer(model, base.config.render_width, base.config.render_height, like)

    def lab_render() -> float:
        t0 = time.perf_counter()
        for _ in range(frames):
            env.render()
        return time.perf_counter() - t0

    def bare_render() -> float:
        t0 = time.perf_counter()
        for _ in range(frames):
            bare.update_scene(data, camera=camera)
            bare.render()
        return time.perf_counter() - t0

    bare.update_scene(data, camera=camera)
    identical = bool(np.array_equal(first, bare.render()))
    times = interleaved({"bare": bare_render, "lab": lab_render}, repeats=repeats)
    bare.close()
    env.close()
    return {"times": times, "per_frame_s": summary(times, frames), "frames_per_repeat": frames,
            "size": [base.config.render_width, base.config.render_height], "camera": camera,
            "frames_identical": identical, "ratio": ratio_entry(times, "lab", "bare", invert=True)}


def camera_task(env_id: str, camera: Camera) -> type:
    """The task of ``env_id`` observing ``camera`` as well (a subclass, as tests build them)."""
    import gymnasium as gym

    from lab.envs.registry import env_class

    env = env_class(gym.spec(env_id).entry_point)
    return env.observing(*env.observation_channels, camera, name=f"{env.__name__}With{camera.name.title()}Camera")


def _camera_vs_bare(env_id: str, camera: Camera, *, episodes: int, steps: int, repeats: int) -> dict:
    from gymnasium.wrappers import OrderEnforcing, TimeLimit

    task = camera_task(env_id, camera)
    base = task()
    env = TimeLimit(OrderEnforcing(base), base.config.max_episode_steps)  # as lab.make wraps
    physics = base.physics.simulation
    model, n = physics.model, physics.n_substeps
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    actions = rng.uniform(base.action_space.low, base.action_space.high,
                          size=(episodes, steps, *base.action_space.shape)) * 0.2
    starts = []
    for ep in range(episodes):
        env.reset(seed=ep)
        starts.append((physics.data.qpos.copy(), physics.data.qvel.copy(), physics.data.act.copy()))
    lab_renderer = base.physics.renderer(camera)
    bare = _bare_renderer(model, camera.width, camera.height, lab_renderer)
    home = model.key("home").id

    def lab_channel() -> float:
        total = 0.0
        for ep in range(episodes):
            env.reset(seed=ep)
            t0 = time.perf_counter()
            for a in actions[ep]:
                env.step(a)
            total += time.perf_counter() - t0
        return total

    def bare_channel() -> float:
        total = 0.0
        for ep in range(episodes):
            mujoco.mj_resetDataKeyframe(model, data, home)
            data.qpos[:], data.qvel[:], data.act[:] = starts[ep]  # act: actuator states (the arm's 10 ms lag)
            ctrl = data.ctrl
            t0 = time.perf_counter()
            for a in actions[ep]:
                ctrl[:] = a
                for _ in range(n):
                    mujoco.mj_step(model, data)
                bare.update_scene(data, camera=camera.name)
                bare.render()
            total += time.perf_counter() - t0
        return total

    env.reset(seed=0)
    obs, *_ = env.step(actions[0][0])
    bare.update_scene(physics.data, camera=camera.name)
    identical = bool(np.array_equal(obs[camera.name], bare.render()))
    times = interleaved({"bare": bare_channel, "lab": lab_channel}, repeats=repeats)
    bare.close()
    env.close()
    per = episodes * steps
    return {"times": times, "per_frame_s": summary(times, per), "frames_per_repeat": per,
            "size": [camera.width, camera.height], "frames_identical": identical,
            "ratio": ratio_entry(times, "lab", "bare", invert=True)}


CAMERAS = {"lab/CartPole-v0": (Camera("side", 64, 48), Camera("track", 64, 48)),
           "lab/Pendulum-v0": (Camera("front", 64, 48),)}


@benchmark("env-render", "frames/s of lab render() and of camera observation channels vs a bare mujoco.Renderer "
                         "of the same scene and size")
def env_render(quick: bool) -> dict:
    # Quick: tiny frames (the env's render() size is overridden) so that it runs in seconds.
    frames, repeats, size = (1, 5, (32, 24)) if quick else (10, 7, None)
    episodes, steps = (1, 2) if quick else (1, 10)
    headline, detail = {}, {"MUJOCO_GL": os.environ.get("MUJOCO_GL", ""), "gl_backend": lab.sim.GL_BACKEND}
    for env_id in lab.list_envs():
        result = _render_vs_bare(env_id, frames=frames, repeats=repeats, size=size)
        detail[f"{env_id}:render"] = result
        per = result["per_frame_s"]
        w, h = result["size"]
        headline[f"render_ratio_raw[{env_id}:render]"] = _headline(
            result["ratio"], RENDER_TARGET,
            f"render() {w}x{h} {1 / per['lab']['median']:.0f} frames/s vs bare mujoco.Renderer "
            f"{1 / per['bare']['median']:.0f} (MUJOCO_GL={detail['MUJOCO_GL']})")
    for env_id, cameras in CAMERAS.items():
        if env_id not in lab.list_envs():
            continue
        for camera in cameras:
            if quick:
                camera = Camera(camera.name, 16, 12, camera.rate_hz)
            result = _camera_vs_bare(env_id, camera, episodes=episodes, steps=steps, repeats=repeats)
            detail[f"{env_id}:camera={camera.name}"] = result
            per = result["per_frame_s"]
            headline[f"render_ratio_raw[{env_id}:camera={camera.name}]"] = _headline(
                result["ratio"], RENDER_TARGET,
                f"Camera channel {camera.width}x{camera.height} through env.step {1 / per['lab']['median']:.0f} "
                f"frames/s vs bare mj_step + mujoco.Renderer {1 / per['bare']['median']:.0f} "
                f"(MUJOCO_GL={detail['MUJOCO_GL']})")
    return {"headline": headline, "detail": detail}


MOTH_ENV = "lab/MothFlight-v0"


@benchmark("moth-view", "frames/s of the moth's fogged 96x32 view through MothFlight's eye channel (env.step) vs a "
                        "bare mujoco.Renderer of the same scene, size and flags drawing every trunk")
def moth_view(quick: bool) -> dict:
    """The moth task renders its eye every control step with the trunks that cannot reach a
    pixel hidden (the same pixels, checked here); the bare candidate draws the whole forest at
    the states the env visited (``mj_forward`` then ``update_scene`` + ``render``), the cost of
    a naive fogged view. ``detail`` also has control steps per second of the same flight with
    the eye at each of ``MOTH_SIZES``."""
    from lab.domains.moth import constants, hawkmoth

    steps, repeats = (10, 2) if quick else (100, 7)
    env = lab.make(MOTH_ENV)
    base = env.unwrapped
    moth = hawkmoth(env, seed=0)
    obs, _ = env.reset(seed=0)
    actions, states = [], []
    for _ in range(steps):  # the moth's own flight, replayed by both candidates
        actions.append(moth.act(obs))
        states.append((base.physics.data.qpos.copy(), base.physics.data.qvel.copy()))
        obs, *_ = env.step(actions[-1])
    model = base.physics.model
    camera = base.observation_cameras[0]
    bare = _bare_renderer(model, camera.width, camera.height, base.physics.renderer(camera))
    data = mujoco.MjData(model)

    def lab_channel() -> float:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        return time.perf_counter() - t0

    def bare_channel() -> float:
        t0 = time.perf_counter()
        for qpos, qvel in states:
            data.qpos[:], data.qvel[:] = qpos, qvel
            mujoco.mj_forward(model, data)
            bare.update_scene(data, camera=constants.EYE_CAMERA)
            bare.render()
        return time.perf_counter() - t0

    env.reset(seed=0)
    seen, *_ = env.step(actions[0])
    data.qpos[:], data.qvel[:] = base.physics.data.qpos, base.physics.data.qvel
    mujoco.mj_forward(model, data)
    bare.update_scene(data, camera=constants.EYE_CAMERA)
    identical = bool(np.array_equal(seen[constants.EYE_CAMERA], bare.render()))
    times = interleaved({"bare": bare_channel, "lab": lab_channel}, repeats=repeats)
    bare.close()
    env.close()
    per = summary(times, steps)
    ratio = ratio_entry(times, "lab", "bare", invert=True)
    by_size = {f"{w}x{h}": 1.0 / summary(_eye_at(w, h, actions, repeats), steps)["lab"]["median"]
               for w, h in MOTH_SIZES}
    return {"headline": {"moth_view_ratio_raw": _headline(
                ratio, "> 1",
                f"moth eye {camera.width}x{camera.height} through env.step {1 / per['lab']['median']:.0f} frames/s vs "
                f"bare mujoco.Renderer of all {constants.TREE_COUNT} trunks {1 / per['bare']['median']:.0f} "
                f"(MUJOCO_GL={os.environ.get('MUJOCO_GL', '')})")},
            "detail": {"times": times, "per_frame_s": per, "frames_per_repeat": steps, "frames_identical": identical,
                       "size": [camera.width, camera.height], "ratio": ratio, "control_steps_per_s_by_eye_size": by_size}}


# The eye sizes the moth's resolution was chosen among (models/moth_arena/README.md).
MOTH_SIZES = ((48, 16), (96, 32), (192, 64), (384, 128))


def _eye_at(width: int, height: int, actions, repeats: int) -> dict[str, list[float]]:
    """Times of the moth's flight (``actions``) through ``env.step`` with the eye at another size."""
    from lab.domains.moth import constants
    from lab.domains.moth.tasks import MothFlight

    env = MothFlight.observing(Camera(constants.EYE_CAMERA, width, height, fog=True), name=f"MothFlight{width}x{height}")()

    def run() -> float:
        return timed_steps(env, actions)

    times = interleaved({"lab": run}, repeats=repeats)
    env.close()
    return times
