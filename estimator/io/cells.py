"""Delimited cells to a DataFrame with ``pandas.read_csv``, errors made precise."""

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
    """Columns 0..n_fields-1 as pandas parses them (numbers as float64, the rest as text),
    missing marks (``MISSING_MARKS``) as NaN.

    ``spare_fields`` extra trailing fields per row are allowed and dropped
    (LabChart appends comments); ``line_offset`` is added to line numbers in
    messages when the stream is a part of the file. A stream other than a path must
    be seekable.

    The file is parsed first without looking for missing marks, which costs the parser
    several per cent on every cell, and again with it only when a kept column came back
    as text holding one. A mark is never a number, so a column without any parses to the
    same values either way: the frame is the same as one pass with the marks would give.
    """
    frame = _parse(
        stream,
        name,
        sep,
        decimal,
        skiprows,
        n_fields + spare_fields,
        encoding,
        line_offset,
        marks=False,
    )
    kept: pd.DataFrame = frame.iloc[:, :n_fields] if spare_fields else frame
    if any(_holds_marks(kept[column]) for column in kept.columns):
        if not isinstance(stream, str):
            stream.seek(0)
        frame = _parse(
            stream,
            name,
            sep,
            decimal,
            skiprows,
            n_fields + spare_fields,
            encoding,
            line_offset,
            marks=True,
        )
        kept = frame.iloc[:, :n_fields] if spare_fields else frame
    return kept


def _holds_marks(column: pd.Series) -> bool:
    """Whether a column parsed without the missing marks holds one (only text can)."""
    if pd.api.types.is_numeric_dtype(column) or pd.api.types.is_bool_dtype(column):
        return False
    return bool(column.isin(MISSING_MARKS).any())


def _parse(
    stream: str | io.IOBase,
    name: str,
    sep: str,
    decimal: str,
    skiprows: int,
    n_columns: int,
    encoding: str | None,
    line_offset: int,
    *,
    marks: bool,
) -> pd.DataFrame:
    """One ``pandas.read_csv`` pass, its errors as RecordingErrors naming the line."""
    try:
        frame: pd.DataFrame = pd.read_csv(
            cast(Any, stream),  # a text stream; the stubs do not list io.IOBase
            sep=sep,
            decimal=decimal,
            header=None,
            names=range(n_columns),
            skiprows=skiprows,
            na_filter=marks,
            na_values=list(MISSING_MARKS) if marks else None,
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
    return frame
