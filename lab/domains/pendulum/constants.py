"""The pendulum's physical constants and rates, each once, with its source.

001 (Schaal 1997, Fig. 1a, §2.1) gives the task: a torque-limited pendulum swung up from
hanging, 60 Hz, 60 s trials. Its constants are Doya's (2000, *Reinforcement Learning in
Continuous Time and Space*), which 001 does not give.
``models/pendulum/pendulum.xml`` repeats them (XML cannot import Python); the suite tests
check that the compiled model agrees.
"""

from __future__ import annotations

import numpy as np

GRAVITY = 9.81  # m/s^2, Doya 2000
MASS = 1.0  # m (kg), a point mass at the tip, Doya 2000
LENGTH = 1.0  # l (m), Doya 2000
FRICTION = 0.01  # mu (N m s/rad), viscous, Doya 2000
MAX_TORQUE = 5.0  # |u| <= 5 N m < m g l, so the pendulum must be pumped up, Doya 2000
CONTROL_RATE_HZ = 60.0  # 001: demonstrations "sampled at 60Hz"
TRIAL_SECONDS = 60.0  # 001: "Each trial lasted 60 seconds"
UP_INTERVAL = (-np.pi / 2, np.pi / 2)  # 001's T_up counts the time with theta in [-pi/2, pi/2]
