"""The time axis: rows without a time, order of the samples, length of the recording."""

from __future__ import annotations

import numpy as np

from estimator.errors import RecordingError
from estimator.io.missing import missing_samples
from estimator.io.table import RowLocator

MIN_DURATION_S = 60.0


def trailing_empty_rows(filled: np.ndarray) -> int:
    """How many rows at the end have no value at all (blank lines at the end of a file)."""
    last = np.flatnonzero(filled)
    return int(filled.size - (last[-1] + 1)) if last.size else int(filled.size)


def rows_with_time(
    t_s: np.ndarray, column: str, rows: RowLocator
) -> tuple[np.ndarray | None, list[str]]:
    """Indices of the rows that have a time; None when all have one."""
    missing = missing_samples(t_s, f"time (column {column!r})")
    if missing is None:
        return None, []
    first = rows.where(int(np.argmax(missing)))
    return np.flatnonzero(~missing), [
        f"{int(missing.sum())} rows without a time value were left out (the first at {first})"
    ]


def increases_strictly(t_s: np.ndarray) -> bool:
    """Every value above the one before it (false wherever a NaN is involved)."""
    return bool(np.all(t_s[1:] > t_s[:-1]))


def is_clean_time(t_s: np.ndarray) -> bool:
    """Complete, finite and strictly increasing, proved by one comparison pass: a NaN fails
    every comparison, and values between two finite ends are finite."""
    return (
        t_s.size >= 2
        and bool(np.isfinite(t_s[0]) and np.isfinite(t_s[-1]))
        and increases_strictly(t_s)
    )


def check_increasing(
    t_s: np.ndarray, row_of: np.ndarray | None, column: str, rows: RowLocator
) -> None:
    """Time must increase strictly; say where it does not (``row_of``: table row of each sample)."""
    if increases_strictly(t_s):
        return
    steps = np.diff(t_s)
    k = int(np.argmax(~(steps > 0)))
    first_row = k if row_of is None else int(row_of[k])
    second_row = k + 1 if row_of is None else int(row_of[k + 1])
    here, before = rows.where(second_row), rows.where(first_row)
    if steps[k] == 0:
        raise RecordingError(
            f"column {column!r}: the time {t_s[k]:g} s appears twice ({before} and {here}); "
            "time must increase from row to row"
        )
    raise RecordingError(
        f"column {column!r}: time goes back at {here} ({t_s[k + 1]:g} s after {t_s[k]:g} s "
        f"at {before}); time must increase from row to row"
    )


def check_duration(t_s: np.ndarray) -> None:
    duration = float(t_s[-1] - t_s[0]) if t_s.size else 0.0
    if duration < MIN_DURATION_S:
        raise RecordingError(
            f"the recording lasts {duration:.1f} s ({t_s.size} samples); at least "
            f"{MIN_DURATION_S:.0f} s are needed to hold one cycle"
        )
