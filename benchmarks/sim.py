"""Simulation-layer benchmarks: what the noise wrappers and rendering effects cost."""

from __future__ import annotations

import numpy as np

from lab.harness.bench import benchmark, side_by_side
from lab.sim import ActuatorNoise, Renderer, SensorNoise, Simulation, load_model


def mujoco_data_like(model, sim: Simulation):
    """A simulation of ``model`` in the same state as ``sim`` (for rendering side by side)."""
    twin = Simulation(model, sim.control_dt)
    twin.reset(qpos=sim.qpos(), qvel=sim.qvel())
    return twin.data

CARTPOLE_STD = {"cart_position": 0.005, "cart_velocity": 0.02, "pole_angle": 0.005, "pole_angular_velocity": 0.02}


@benchmark("sim-wrappers", "cart-pole control steps: bare Simulation vs with sensor + actuator noise wrappers")
def sim_wrappers(quick: bool) -> dict:
    steps = 200 if quick else 2000
    bare = Simulation.from_name("cartpole", control_rate_hz=60)
    noisy = ActuatorNoise(SensorNoise(Simulation.from_name("cartpole", control_rate_hz=60), CARTPOLE_STD), 0.5)
    names = list(CARTPOLE_STD)
    for sim in (bare, noisy):
        sim.reset(rng=np.random.default_rng(0))

    def loop(sim):
        def go():
            for _ in range(steps):
                sim.step([0.0])
                sim.sensors(names)
        return go

    timing = side_by_side({"bare": loop(bare), "noisy": loop(noisy)}, repeats=5 if quick else 15)
    timing["control_steps_per_s"] = {k: steps / v for k, v in timing["median_s"].items()}
    return timing


@benchmark("render-effects", "off-screen 320x240 frames: the lab default (no shadow map, no reflections) vs a 4096 shadow map with shadows and reflections on")
def render_effects(quick: bool) -> dict:
    sim = Simulation.from_name("cartpole", control_rate_hz=60)
    sim.reset(qpos=[0.2, 0.1])
    frames = 5 if quick else 30
    plain = Renderer(sim.model)

    def with_shadow_map(spec):  # the lab's models ship with no shadow map at all
        spec.visual.quality.shadowsize = 4096

    lit = load_model("cartpole", edit=with_shadow_map)
    fancy = Renderer(lit, shadows=True, reflections=True)
    lit_data = mujoco_data_like(lit, sim)

    def draw(renderer, data):
        def go():
            for _ in range(frames):
                renderer.render(data, "side")
        return go

    timing = side_by_side({"effects_off": draw(plain, sim.data), "effects_on": draw(fancy, lit_data)},
                          repeats=3 if quick else 10)
    timing["frames_per_s"] = {k: frames / v for k, v in timing["median_s"].items()}
    plain.close()
    fancy.close()
    return timing
