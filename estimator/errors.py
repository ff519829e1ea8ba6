"""Errors for input the estimator cannot use.

Each carries a message written for the person who supplied the input: what is
wrong and where (line, column, cycle). Callers show ``str(error)`` as it is.
"""


class EstimatorError(ValueError):
    """Base class: the input cannot give a trustworthy result."""


class RecordingError(EstimatorError):
    """The recording file cannot be read or normalised."""


class GeometryError(EstimatorError):
    """The limb geometry is impossible or inconsistent with the recording."""


class AnalysisError(EstimatorError):
    """The recording was read but holds no analysable cycle."""
