"""The hawkmoth arena of Boots & Fox (000, §4.2, Fig. 3): a tethered *Manduca sexta* steering
through a rendered forest of cylinders, its turning torque turning the world.

Model ``models/moth_arena/`` (generated from ``constants`` by ``models/moth_arena/generate.py``);
forests in ``forest``; task ``fly`` (``lab/MothFlight-v0``: the moth's fogged view); expert
``hawkmoth``, the visually guided steering model of ``experts``.
"""

from lab.domains.moth.experts import hawkmoth
from lab.domains.moth.tasks import MothConfig, MothFlight
from lab.domains.suite import Domain, Expert, SuiteTask, register

DOMAIN = register(Domain(
    name="moth",
    model="moth_arena",
    description="Boots & Fox's tethered hawkmoth: rotation command, 96x32 fogged view, 20 Hz, forest ring (000 Fig. 3)",
    tasks=(SuiteTask("fly", "lab/MothFlight-v0", "lab.domains.moth.tasks:MothFlight",
                "fly 30 s through the forest from the centre without hitting a trunk; reward seconds flown"),),
    experts=(Expert("hawkmoth", hawkmoth,
                    "a modelled moth: motion detectors, looming-triggered saccades, optic-flow balancing, motor noise"),),
))

__all__ = ["DOMAIN", "MothConfig", "MothFlight", "hawkmoth"]
