"""Errors raised by the simulation layer."""

from __future__ import annotations


class ModelError(ValueError):
    """An MJCF model could not be found or compiled (the message carries MuJoCo's line info)."""


class SimulationError(RuntimeError):
    """The simulation diverged: a MuJoCo warning fired or the state became non-finite.

    Attributes:
        time: simulation time in seconds at which the problem was detected.
        quantity: what went wrong, e.g. ``"qvel[1]"`` or ``"mjWARN_BADQACC"``.
    """

    def __init__(self, message: str, *, time: float, quantity: str):
        super().__init__(f"{message} (t = {time:.6g} s, quantity: {quantity})")
        self.reason = message
        self.time = time
        self.quantity = quantity

    def blaming(self, suspect: str) -> SimulationError:
        """The same error with ``suspect`` (the setting most likely to blame) in its message."""
        return SimulationError(f"{self.reason}; {suspect}", time=self.time, quantity=self.quantity)
