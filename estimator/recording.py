"""The normalised recording: what every reader returns and every analysis takes."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from estimator.binning import sample_spacing_s


@dataclass(frozen=True)
class Recording:
    """A chamber-test recording in SI units.

    ``circumference_m`` is the absolute limb circumference when
    ``circumference_is_absolute`` is true, otherwise the change from the
    start of the recording (the analysis uses only differences, so both
    serve). ``pressure_pa`` is the chamber pressure, or None when the file
    has no pressure channel. ``warnings`` lists, in plain words, every repair
    the reader made.
    """

    t_s: np.ndarray
    circumference_m: np.ndarray
    pressure_pa: np.ndarray | None = None
    circumference_is_absolute: bool = False
    warnings: tuple[str, ...] = field(default_factory=tuple)
    source: str = ""

    @property
    def samples(self) -> int:
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if self.t_s.size else 0.0

    @cached_property
    def sampling_hz(self) -> float:
        """Median sampling rate, robust to the gaps between LabChart blocks; computed once."""
        spacing = sample_spacing_s(self.t_s)
        return 1.0 / spacing if spacing > 0 else 0.0

    def summary(self) -> dict:
        return {
            "samples": self.samples,
            "duration_s": self.duration_s,
            "sampling_hz": self.sampling_hz,
            "warnings": list(self.warnings),
        }
