"""chamberlab simulator: an axisymmetric poroelastic finite-element model of the chamber test.

A pure library on scikit-fem and scipy (METHOD.md section 6): it re-simulates a
test from geometry, materials and protocol, and splits the simulated
circumference curve hold by hold exactly as the estimator splits a measured one.
"""

from simulator.errors import SimulatorError
from simulator.materials import Skin, Tissue
from simulator.protocol import Cycle, Protocol, TimeSteps
from simulator.simulation import CycleResult, FieldSnapshot, Scenario, SimulationResult, simulate
from simulator.version import __version__

__all__ = [
    "Cycle",
    "CycleResult",
    "FieldSnapshot",
    "Protocol",
    "Scenario",
    "SimulationResult",
    "SimulatorError",
    "Skin",
    "TimeSteps",
    "Tissue",
    "__version__",
    "simulate",
]
