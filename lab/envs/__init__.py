"""The Gymnasium face of the lab: ``MujocoEnv`` (the base env over a domain's MJCF model and
task), observation channels, and the env-id registry. The domains themselves, and the suite
that registers their tasks, are in ``lab.domains``.
"""

from lab.envs.base import EnvConfig, MujocoEnv
from lab.envs.channels import Camera, Sensors
from lab.envs.registry import make, register, registered

__all__ = ["Camera", "EnvConfig", "MujocoEnv", "Sensors", "make", "register", "registered"]
