"""The cart-pole's physical constants, cost and rates, each once, with its source.

001 (Schaal 1997, Fig. 1b, §2.2) gives the pole, the masses and the cost; where it is silent
the comment names the source used instead. ``models/cartpole/cartpole.xml`` repeats the
physical constants (XML cannot import Python); the suite tests check that the compiled model
agrees.
"""

from __future__ import annotations

import numpy as np

GRAVITY = 9.81  # m/s^2, the standard value; 001 does not give it
POLE_COM_DISTANCE = 0.75  # l (m), 001: pivot to the pole's centre of mass (models/cartpole/README.md)
POLE_MASS = 0.15  # m (kg), 001
CART_MASS = 1.0  # m_c (kg), 001
Q_DIAG = (1.25, 1.0, 12.0, 0.25)  # 001: cost weights on (x, x_dot, theta, theta_dot)
R = 0.01  # 001: cost weight on F
CONTROL_RATE_HZ = 60.0  # 001: "60Hz time series"
MAX_FORCE = 50.0  # N, ours (001 silent): the LQR expert needs ~11 N at theta = 0.1 rad
FAIL_ANGLE = float(np.deg2rad(12.0))  # rad, Barto, Sutton & Anderson (1983); 001 silent
RAIL_LIMIT = 2.4  # m, Barto, Sutton & Anderson (1983); 001 silent
# The nominal encoder noise, in the env's sensor names (ours; 001 only says "noisy"):
# 5 mm, 2 cm/s, 5 mrad, 20 mrad/s. cartpole-noise and cartpole-q-noise give noise in its units.
NOMINAL_SENSOR_STD = {"cart_position": 0.005, "cart_velocity": 0.02, "pole_angle": 0.005, "pole_angular_velocity": 0.02}
