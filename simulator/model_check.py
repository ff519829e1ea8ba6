"""How well a re-simulation explains a recording: a verdict from the misfit against the
measurement noise and from the structure of the residual (METHOD.md section 6, use (a)).

The residual (simulated − measured circumference change on the plateaus) is split into a
smooth part, its running mean over SMOOTH_S windows within each plateau, and the rest. A
model that explains the recording leaves a residual like the gauge noise: small, and
without a smooth part. A residual with a large smooth part is the model missing the
curve's shape (a wrong drop, a creep too fast or too slow), not noise.

* ``good``: the RMSE is within GOOD_NOISE_RATIO times the measurement noise;
* ``fair``: it is larger, but either the residual is mostly unstructured (the recording is
  noisier than its gauge noise says, e.g. movement) or the misfit stays within
  FAIR_DROP_SHARE of the total drop;
* ``poor``: a structured misfit beyond FAIR_DROP_SHARE of the drop: the model does not
  explain this recording.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

Verdict = Literal["good", "fair", "poor"]
SMOOTH_S = 10.0  # a creep or drop misfit lasts longer; the gauge noise and pulse do not
GOOD_NOISE_RATIO = 3.0
STRUCTURED_SHARE = 0.5  # of the RMSE, carried by the smooth part
FAIR_DROP_SHARE = 0.10


def systematic_rms_m(
    t_s: npt.ArrayLike,
    residual_m: npt.ArrayLike,
    windows_s: Sequence[tuple[float, float]],
    smooth_s: float = SMOOTH_S,
) -> tuple[float, float]:
    """(RMSE, RMS of the smooth part) of the residual on the windows (the plateaus), NaN
    samples left out; each window is cut into ``smooth_s`` bins and a sample's smooth part
    is its bin's mean. (NaN, NaN) when no sample lies on a window."""
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(residual_m, dtype=float)
    keep = np.isfinite(t) & np.isfinite(r)
    bins = np.full(t.size, -1, dtype=np.int64)
    offset = 0
    for start, stop in windows_s:
        inside = keep & (t >= start) & (t <= stop)
        count = max(1, math.ceil((stop - start) / smooth_s))
        index = np.minimum(((t[inside] - start) // smooth_s).astype(np.int64), count - 1)
        bins[inside] = offset + index
        offset += count
    used = bins >= 0
    if not np.any(used):
        return math.nan, math.nan
    _, inverse = np.unique(bins[used], return_inverse=True)
    values = r[used]
    means = np.bincount(inverse, weights=values) / np.bincount(inverse)
    return float(np.sqrt(np.mean(values**2))), float(np.sqrt(np.mean(means[inverse] ** 2)))


@dataclass(frozen=True)
class ModelCheck:
    """The verdict and the numbers it rests on (m)."""

    verdict: Verdict
    rmse_m: float
    noise_m: float
    systematic_m: float
    total_drop_m: float

    @property
    def noise_ratio(self) -> float:
        return self.rmse_m / self.noise_m

    @property
    def structured_share(self) -> float:
        return self.systematic_m / self.rmse_m if self.rmse_m > 0 else 0.0

    @property
    def drop_share(self) -> float:
        return self.rmse_m / self.total_drop_m if self.total_drop_m > 0 else math.inf


def model_check(
    rmse_m: float, noise_m: float, systematic_m: float, total_drop_m: float
) -> ModelCheck:
    """The verdict on a re-simulation whose plateau residual has RMSE ``rmse_m``, of which
    ``systematic_m`` is smooth, against a measurement noise ``noise_m`` (the robust scale
    of the samples about the creep lines) and the recording's largest drop; ValueError for
    a noise that is not positive or a negative misfit."""
    if not (noise_m > 0 and rmse_m >= 0 and systematic_m >= 0):
        raise ValueError(
            f"a model check needs a positive noise and non-negative misfits, got noise "
            f"{noise_m!r} m, RMSE {rmse_m!r} m, smooth part {systematic_m!r} m"
        )
    verdict: Verdict
    if rmse_m <= GOOD_NOISE_RATIO * noise_m:
        verdict = "good"
    elif systematic_m < STRUCTURED_SHARE * rmse_m or rmse_m <= FAIR_DROP_SHARE * total_drop_m:
        verdict = "fair"
    else:
        verdict = "poor"
    return ModelCheck(verdict, rmse_m, noise_m, systematic_m, total_drop_m)
