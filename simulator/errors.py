"""Errors the simulator raises for unusable input or a failed solve."""

from __future__ import annotations


class SimulatorError(ValueError):
    """The simulation cannot be run or did not converge; the message says why and where."""
