"""The slotcar of Boots & Fox (000, §4.1, Fig. 2): a 1:32 car with a hood IMU racing a 14 m
track, driven by a robot that watches it from an overhead camera.

Model ``models/slotcar/`` (generated from ``constants`` by ``models/slotcar/generate.py``);
track geometry in ``track``; tasks ``race`` (``lab/Slotcar-v0``: the IMU) and ``race-seen``
(``lab/SlotcarSeen-v0``: the IMU and the overhead camera's frames); expert ``camera-driver``.
"""

from lab.domains.slotcar.experts import camera_driver
from lab.domains.slotcar.tasks import SlotcarConfig, SlotcarRace, SlotcarRaceSeen
from lab.domains.suite import Domain, Expert, SuiteTask, register

DOMAIN = register(Domain(
    name="slotcar",
    model="slotcar",
    description="Boots & Fox's slotcar: 0-255 motor command, hood IMU, 10 Hz, 14 m track (000 Fig. 2)",
    tasks=(SuiteTask("race", "lab/Slotcar-v0", "lab.domains.slotcar.tasks:SlotcarRace",
                "race laps without de-slotting; reward metres of progress along the slot"),
           SuiteTask("race-seen", "lab/SlotcarSeen-v0", "lab.domains.slotcar.tasks:SlotcarRaceSeen",
                "the race, observed by the IMU and the overhead camera (160x90 frames)")),
    experts=(Expert("camera-driver", camera_driver,
                    "000's robot driver: overhead-camera position, minimum-lap-time speed profile, speed feedback"),),
))

__all__ = ["DOMAIN", "SlotcarConfig", "SlotcarRace", "SlotcarRaceSeen", "camera_driver"]
