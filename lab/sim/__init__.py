"""The simulation layer: the only code in the lab that imports mujoco.

Loading MJCF by name, control-rate stepping, sensor read-out, seeded sensor/actuator noise,
delayed sensors (MuJoCo's own sensor history), divergence checks, linearisation, off-screen
rendering and MP4 video writing.
"""

from lab.sim.gl_backend import GL_BACKEND  # noqa: F401  (must run before mujoco is imported)

from lab.sim.errors import ModelError, SimulationError
from lab.sim.model import list_models, load_model, model_folder, model_path, models_dir
from lab.sim.noise import ActuatorNoise, ForceDisturbance, SensorNoise, SimulationWrapper
from lab.sim.render import Renderer, VideoWriter, read_video
from lab.sim.simulation import Simulation, substeps_per_control_step

__all__ = [
    "GL_BACKEND",
    "ActuatorNoise",
    "ForceDisturbance",
    "ModelError",
    "Renderer",
    "SensorNoise",
    "Simulation",
    "SimulationError",
    "SimulationWrapper",
    "VideoWriter",
    "list_models",
    "load_model",
    "model_folder",
    "model_path",
    "models_dir",
    "read_video",
    "substeps_per_control_step",
]
