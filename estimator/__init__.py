"""chamberlab estimator: shear modulus and permeability from a chamber-test recording.

A pure library (numpy, scipy, pandas): dataclasses in, dataclasses out. The
science it implements is specified in METHOD.md; each numerical function
cites the equation it computes.
"""

from estimator.errors import AnalysisError, EstimatorError, GeometryError, RecordingError
from estimator.recording import Recording
from estimator.version import __version__

__all__ = [
    "AnalysisError",
    "EstimatorError",
    "GeometryError",
    "Recording",
    "RecordingError",
    "__version__",
]
