"""What every format reader hands on: named columns of raw cells, and where each row was."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from estimator.io.header import ColumnHeader


@dataclass(frozen=True)
class RowLocator:
    """Maps a 0-based table row to its line (or sheet row) in the file, for messages.

    The table is made of blocks of consecutive rows; block ``k`` starts at
    table row ``first_rows[k]``, which is line ``first_lines[k]`` (1-based).
    """

    first_rows: tuple[int, ...]
    first_lines: tuple[int, ...]
    word: str = "line"

    def line(self, row: int) -> int:
        block = int(np.searchsorted(self.first_rows, row, side="right")) - 1
        return self.first_lines[block] + row - self.first_rows[block]

    def where(self, row: int) -> str:
        return f"{self.word} {self.line(row)}"


@dataclass(frozen=True)
class RawTable:
    """Cells as parsed, one DataFrame column per file column (positional labels 0..n-1).

    ``decimal`` is the decimal mark of text cells still to convert; ``warnings``
    are repairs the format reader already made (e.g. joining LabChart blocks).
    """

    headers: tuple[ColumnHeader, ...]
    frame: pd.DataFrame
    rows: RowLocator
    description: str
    decimal: str = "."
    warnings: tuple[str, ...] = ()
