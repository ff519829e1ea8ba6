"""Readers of plethysmograph recordings: CSV/TSV/semicolon text, LabChart text, Excel .xlsx.

``read_recording`` detects the format and the channels, converts to SI and
makes only safe repairs, each reported in ``Recording.warnings``;
``ColumnMapping`` overrides the detection.
"""

from estimator.io.mapping import ColumnMapping
from estimator.io.reader import read_recording

__all__ = ["ColumnMapping", "read_recording"]
