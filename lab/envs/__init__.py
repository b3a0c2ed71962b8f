"""The Gymnasium face of the lab: ``MujocoEnv`` (the env that runs a domain's ``Task`` over its
MJCF model and ``Physics``), observation channels, and the env-id registry. The domains
themselves, and the suite that registers their tasks, are in ``lab.domains``.
"""

from lab.envs.base import EnvConfig, MujocoEnv
from lab.envs.channels import Camera, Sensors
from lab.envs.physics import Physics
from lab.envs.registry import make, register, registered
from lab.envs.task import Task

__all__ = ["Camera", "EnvConfig", "MujocoEnv", "Physics", "Sensors", "Task", "make", "register", "registered"]
