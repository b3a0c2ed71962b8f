"""The numbers the papers give, each defined once, with its source.

Citations use the file names in ``shared/papers/``:
``001`` = Schaal, *Learning From Demonstration* (NIPS 1997), ``001_3a6357e38e4add15.txt``;
``000`` = Boots & Fox, *Learning Dynamic Policies from Demonstration* (2013), ``000_d053c80a56c647a8.txt``.
Where a paper is silent the value's comment names the source used instead. The MJCF files
repeat the physical constants (XML cannot import Python); ``tests/test_models.py`` checks that
the compiled models agree with this module.
"""

from __future__ import annotations

from dataclasses import dataclass

GRAVITY = 9.81  # m/s^2; Doya (2000) for the pendulum, used for every domain.


@dataclass(frozen=True)
class CartPoleFacts:
    """001, Fig. 1b and Sec. 2.2."""

    pole_com_distance: float = 0.75  # l (m): pivot to the pole's centre of mass, see models/cartpole.md
    pole_mass: float = 0.15  # m (kg)
    cart_mass: float = 1.0  # m_c (kg)
    Q_diag: tuple[float, ...] = (1.25, 1.0, 12.0, 0.25)  # cost weights on (x, x_dot, theta, theta_dot)
    R: float = 0.01  # cost weight on F
    control_rate_hz: float = 60.0  # "60Hz time series"
    demo_seconds: float = 30.0  # "a 30 second demonstration"
    q_learning_pi_steps: int = 12  # "after about 120 seconds (12 policy iteration steps)"
    q_learning_seconds: float = 120.0


@dataclass(frozen=True)
class PendulumFacts:
    """001, Fig. 1a and Sec. 2.1; physical constants from Doya (2000), as REFERENCES.md notes."""

    mass: float = 1.0  # m (kg), Doya 2000
    length: float = 1.0  # l (m), Doya 2000
    friction: float = 0.01  # mu (N m s/rad), Doya 2000
    max_torque: float = 5.0  # |u| <= 5 < m g l, Doya 2000
    control_rate_hz: float = 60.0  # 001: demonstrations "sampled at 60Hz"
    trial_seconds: float = 60.0  # 001: "Each trial lasted 60 seconds"
    up_interval: tuple[float, float] = (-1.5707963267948966, 1.5707963267948966)  # T_up: theta in [-pi/2, pi/2]
    good_t_up_seconds: float = 45.0  # 001: "Good performance is characterized by T_up > 45s"
    n_demonstrations: int = 5  # 001: "5 successful trials starting from different initial conditions"
    mental_trials_per_trial: int = 5  # 001 Sec. 2.1.2: "five mental trials"
    learning_runs: int = 10  # 001: "average of 10 learning trials"


CARTPOLE = CartPoleFacts()
PENDULUM = PendulumFacts()
