"""Delimited cells to a DataFrame with one ``pandas.read_csv`` call, errors made precise."""

from __future__ import annotations

import io
import re
from typing import Any, cast

import pandas as pd

from estimator.errors import RecordingError
from estimator.io.dialect import MISSING_MARKS

_FIELD_COUNT = re.compile(r"Expected (\d+) fields in line (\d+), saw (\d+)")


def read_cells(
    stream: str | io.IOBase,
    *,
    name: str,
    sep: str,
    decimal: str,
    skiprows: int,
    n_fields: int,
    encoding: str | None,
    spare_fields: int = 0,
    line_offset: int = 0,
) -> pd.DataFrame:
    """Columns 0..n_fields-1 as pandas parses them (numbers as float64, the rest as text).

    ``spare_fields`` extra trailing fields per row are allowed and dropped
    (LabChart appends comments); ``line_offset`` is added to line numbers in
    messages when the stream is a part of the file.
    """
    try:
        frame: pd.DataFrame = pd.read_csv(
            cast(Any, stream),  # a text stream; the stubs do not list io.IOBase
            sep=sep,
            decimal=decimal,
            header=None,
            names=range(n_fields + spare_fields),
            skiprows=skiprows,
            na_values=list(MISSING_MARKS),
            keep_default_na=False,
            skip_blank_lines=False,
            engine="c",
            encoding=encoding,
            encoding_errors="replace",
        )
    except pd.errors.EmptyDataError as error:
        raise RecordingError(f"{name}: no data rows after line {skiprows + line_offset}") from error
    except pd.errors.ParserError as error:
        found = _FIELD_COUNT.search(str(error))
        if found is None:
            raise RecordingError(f"{name}: cannot be parsed as delimited text") from error
        line = int(found[2]) + line_offset
        raise RecordingError(
            f"{name}, line {line}: {found[3]} fields where {found[1]} are expected"
        ) from error
    except (UnicodeError, ValueError, OverflowError) as error:
        raise RecordingError(f"{name}: cannot be read as text ({error})") from error
    kept: pd.DataFrame = frame.iloc[:, :n_fields] if spare_fields else frame
    return kept
