"""Schaal's arm-held pole (001 §2.3, Figs 5-6): a 7-DoF anthropomorphic arm balancing a pole on
its fingertip, watched by 60 Hz stereo vision with 120 ms delay.

Model ``models/arm_pole/``; the command path (fingertip acceleration to joint torques) in
``servo``; the eyes in ``vision``; task ``balance`` (``lab/ArmPole-v0``); expert ``person``,
the modelled demonstrator of ``experts``.
"""

from lab.domains.arm_pole.experts import person
from lab.domains.arm_pole.tasks import ArmPoleBalance, ArmPoleConfig
from lab.domains.suite import Domain, Expert, SuiteTask, register

DOMAIN = register(Domain(
    name="arm_pole",
    model="arm_pole",
    description="Schaal's arm-held pole: fingertip acceleration command, 60 Hz stereo blobs, 120 ms delay (001 Figs 5-6)",
    tasks=(SuiteTask("balance", "lab/ArmPole-v0", "lab.domains.arm_pole.tasks:ArmPoleBalance",
                "balance the pole on the fingertip for 60 s, seeing it through delayed stereo vision; reward seconds balanced"),),
    experts=(Expert("person", person,
                    "a modelled person: Kalman filter and prediction across the delay with their own pole model, "
                    "efference copy, integral recentring, signal-dependent motor noise"),),
))

__all__ = ["DOMAIN", "ArmPoleBalance", "ArmPoleConfig", "person"]
