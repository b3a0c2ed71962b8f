"""The pendulum's equations of motion, written once: ``m l² θ̈ = −μ θ̇ + m g l sin θ + u``,
θ = 0 upright (Doya 2000). Used by the swing-up teacher's optimiser (CasADi symbols), by the
CTD learner as its "true model" (the swing-up ablation) and by the tests that check the MJCF
model against them.
"""

from __future__ import annotations

import numpy as np

from lab.domains.pendulum.constants import FRICTION, GRAVITY, LENGTH, MASS

INERTIA = MASS * LENGTH * LENGTH  # m l² (kg m²) about the pivot
GRAVITY_TORQUE = MASS * GRAVITY * LENGTH  # m g l (N m), the largest torque gravity exerts


def angular_acceleration(theta, omega, u, *, sin=np.sin):
    """θ̈ for angle ``theta``, rate ``omega`` and torque ``u``; ``sin`` lets symbolic callers
    (CasADi's ``ca.sin``) use the same expression."""
    return (-FRICTION * omega + GRAVITY_TORQUE * sin(theta) + u) / INERTIA


def energy(theta, omega):
    """Kinetic plus potential energy (J), zero potential at the pivot's height: ``m g l`` at
    rest upright."""
    return 0.5 * INERTIA * omega**2 + GRAVITY_TORQUE * np.cos(theta)


class PendulumDynamics:
    """The true dynamics as a model of the kind the CTD learner uses (``predict``,
    ``jacobian_u``, ``update``): ``f(x, u) = (θ̇, θ̈)``, ``∂f/∂u = (0, 1/(m l²))``. It learns
    nothing (``update`` is a no-op), and says its ∂f/∂u is a constant (``constant_jacobian_u``)."""

    constant_jacobian_u = np.array([[0.0], [1.0 / INERTIA]])
    constant_jacobian_u.flags.writeable = False

    def predict(self, x, u) -> np.ndarray:
        th, om = float(x[0]), float(x[1])
        return np.array([om, angular_acceleration(th, om, float(np.ravel(u)[0]))])

    def jacobian_u(self, x, u) -> np.ndarray:
        return self.constant_jacobian_u.copy()

    def update(self, x_prev, u_prev, x, *, dt) -> None:
        pass
