"""Doya's torque-limited pendulum (001, Fig. 1a; constants from Doya 2000): swing up and
balance with |u| <= 5 N m < m g l.

Model ``models/pendulum/``; task ``swingup`` (``lab/Pendulum-v0``); experts
``casadi-swingup`` (001's teacher, the default) and ``balance`` (LQR about the upright);
analytic dynamics in ``dynamics``.
"""

from lab.domains.pendulum.experts import balance_expert, swingup_teacher
from lab.domains.pendulum.tasks import PendulumConfig, PendulumSwingUp
from lab.domains.suite import Domain, Expert, SuiteTask, register

DOMAIN = register(Domain(
    name="pendulum",
    model="pendulum",
    description="Doya's torque-limited pendulum: |u| <= 5 N m, 60 Hz (001 Fig. 1a)",
    tasks=(SuiteTask("swingup", "lab/Pendulum-v0", "lab.domains.pendulum.tasks:PendulumSwingUp",
                "swing up from hanging and balance; reward cos(theta), 60 s trials"),),
    experts=(
        Expert("casadi-swingup", swingup_teacher,
               "swing-up teacher: CasADi optimal plan, time-varying LQR tracking, LQR catch at the top"),
        Expert("balance", balance_expert, "LQR about the upright, saturated at the torque limit"),
    ),
))

__all__ = ["DOMAIN", "PendulumConfig", "PendulumSwingUp", "balance_expert", "swingup_teacher"]
