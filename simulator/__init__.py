"""chamberlab simulator: an axisymmetric poroelastic finite-element model of the chamber test.

A pure library on scikit-fem and scipy (METHOD.md section 6): it re-simulates a
test from geometry, materials and protocol, and splits the simulated
circumference curve hold by hold exactly as the estimator splits a measured one.
For a patient it re-simulates the test as it was recorded (replay.py) and
calibrates the squeeze model's M and the skin's effect on μ (calibration.py).
"""

from simulator.calibration import Calibration, CalibrationStep, calibrate
from simulator.errors import SimulationFailedError, SimulationTimeoutError, SimulatorError
from simulator.materials import Skin, Tissue
from simulator.protocol import Cycle, Protocol, RecordedProtocol, TimeSteps, recorded_protocol
from simulator.replay import HoldComparison, Resimulation, detected_protocol, resimulate
from simulator.simulation import CycleResult, FieldSnapshot, Scenario, SimulationResult, simulate
from simulator.stepping import SolverLimits
from simulator.version import __version__

__all__ = [
    "Calibration",
    "CalibrationStep",
    "Cycle",
    "CycleResult",
    "FieldSnapshot",
    "HoldComparison",
    "Protocol",
    "RecordedProtocol",
    "Resimulation",
    "Scenario",
    "SimulationFailedError",
    "SimulationResult",
    "SimulationTimeoutError",
    "SimulatorError",
    "Skin",
    "SolverLimits",
    "TimeSteps",
    "Tissue",
    "__version__",
    "calibrate",
    "detected_protocol",
    "recorded_protocol",
    "resimulate",
    "simulate",
]
