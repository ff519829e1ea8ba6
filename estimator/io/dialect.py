"""Delimiter, decimal mark and header rows of delimited text, from its first lines."""

from __future__ import annotations

import csv
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from estimator.errors import RecordingError
from estimator.io.header import ColumnHeader, headers_from_rows, is_units_row

MISSING_MARKS = ("", "*", "nan", "NaN", "NA", "N/A", "#N/A", "null", "-")
SNIFF_LINES = 200
DECIMAL_SAMPLE = 50
# Tab and semicolon first: with a decimal comma, splitting at commas would also look regular.
DELIMITERS = ("\t", ";", ",")

_DOT_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_COMMA_NUMBER = re.compile(r"[+-]?\d+,\d+([eE][+-]?\d+)?")
_LINE_END = re.compile(r"\r\n|\r|\n")
CLOCK = re.compile(r"\d{1,3}:\d{2}:\d{2}([.,]\d+)?")
# ISO 8601 date and time, as many exports write a time stamp: 2026-12-13 09:30:00.250
DATE_TIME = re.compile(r"\d{4}-\d{2}-\d{2}[ T]" + CLOCK.pattern)


@dataclass(frozen=True)
class Dialect:
    """How a delimited file is laid out; line indices are 0-based."""

    sep: str
    decimal: str
    n_fields: int
    first_data_line: int
    headers: tuple[ColumnHeader, ...] | None
    header_line: int | None


def text_lines(text: str) -> list[str]:
    """The first physical lines, ended as pandas ends them: by CR LF, LF or a lone CR."""
    return _LINE_END.split(text, maxsplit=SNIFF_LINES)[:SNIFF_LINES]


def split_fields(line: str, sep: str) -> list[str]:
    if line and '"' not in line:  # without quotes the csv module would split just the same
        return [cell.strip() for cell in line.split(sep)]
    try:
        fields = next(csv.reader([line], delimiter=sep), [])
    except csv.Error:  # a NUL or stray quote: fields are then what lies between separators
        fields = line.split(sep)
    return [cell.strip() for cell in fields]


def cell_kind(cell: str) -> str:
    """ "missing", "dot", "comma" (a number with that decimal mark), "clock" or "text"."""
    if cell in MISSING_MARKS:
        return "missing"
    if _DOT_NUMBER.fullmatch(cell):
        return "dot"
    if _COMMA_NUMBER.fullmatch(cell):
        return "comma"
    return "clock" if CLOCK.fullmatch(cell) or DATE_TIME.fullmatch(cell) else "text"


def is_data_row(fields: Sequence[str]) -> bool:
    """At least two values, and no more text cells (markers, comments) than values."""
    kinds = Counter(cell_kind(cell) for cell in fields)
    values = kinds["dot"] + kinds["comma"] + kinds["clock"]
    return values >= 2 and values >= kinds["text"]


def decimal_mark(rows: Sequence[Sequence[str]], sep: str, where: str) -> str:
    """ "," when the numbers use a decimal comma, "." otherwise; mixed marks are an error.

    With a comma separator a decimal comma is possible only inside quotes.
    """
    if not any("," in cell for row in rows for cell in row):
        return "."  # no cell holds a comma (the usual case): classifying them can be spared
    kinds = {cell_kind(cell) for row in rows for cell in row}
    if "comma" not in kinds:
        return "."
    dotted = [cell for row in rows for cell in row if cell_kind(cell) == "dot" and "." in cell]
    if dotted:
        raise RecordingError(
            f"{where}: the numbers mix decimal points ({dotted[0]!r}) and decimal commas; "
            "the decimal mark cannot be told"
        )
    return ","


def _row_pattern(sep: str) -> re.Pattern[str]:
    """A whole line of numeric, clock or missing cells separated by ``sep``.

    One regular expression per line keeps sniffing cheap; with a comma
    separator an unquoted number cannot have a decimal comma (quoted lines
    are split with the csv module instead).
    """
    number = r"[+-]?(?:\d+\.?\d*|\.\d+)" if sep == "," else r"[+-]?(?:\d+[.,]?\d*|[.,]\d+)"
    missing = "|".join(re.escape(mark) for mark in MISSING_MARKS if mark)
    times = f"{CLOCK.pattern}|{DATE_TIME.pattern}"
    cell = rf'\s*"?(?:{number}(?:[eE][+-]?\d+)?|{times}|{missing}|)"?\s*'
    return re.compile(rf"{cell}(?:{re.escape(sep)}{cell})+")


_ROWS = {sep: _row_pattern(sep) for sep in DELIMITERS}
_DIGIT = re.compile(r"\d")


def _data_lines(lines: Sequence[str], sep: str) -> dict[int, tuple[int, bool]]:
    """Field count of each line that is a row of values when split at ``sep``, and whether
    it holds values only (the others carry a text column such as markers)."""
    row = _ROWS[sep]
    found = {}
    for i, line in enumerate(lines):
        if sep not in line:
            continue
        if '"' not in line and row.fullmatch(line) and _DIGIT.search(line):
            found[i] = (line.count(sep) + 1, True)
        elif is_data_row(fields := split_fields(line, sep)):
            found[i] = (len(fields), False)
    return found


def _score(data: dict[int, tuple[int, bool]]) -> tuple[int, int]:
    return sum(pure for _, pure in data.values()), len(data)


def sniff_dialect(text: str, name: str) -> Dialect:
    """Choose the delimiter that makes the most lines rows of numbers, then find the header.

    The header is the line just above the first data row with as many fields;
    a line of units may sit between the names and the data.
    """
    lines = text_lines(text)
    candidates = {sep: _data_lines(lines, sep) for sep in DELIMITERS}
    sep = max(DELIMITERS, key=lambda s: _score(candidates[s]))
    data = candidates[sep]
    if not data:
        raise RecordingError(
            f"{name}: no numeric channel found: none of the first {len(lines)} lines is a row "
            "of numbers separated by tabs, semicolons or commas"
        )
    n_fields = Counter(count for count, _ in data.values()).most_common(1)[0][0]
    first = min(i for i, (count, _) in data.items() if count == n_fields)
    sample = [split_fields(lines[i], sep) for i in sorted(data)[:DECIMAL_SAMPLE]]
    decimal = decimal_mark(sample, sep, name)
    above = [i for i in range(first) if lines[i].strip()]
    rows_above = [split_fields(lines[i], sep) for i in above[-2:]]
    if rows_above and len(rows_above[-1]) == n_fields:
        names_above_units = len(rows_above) == 2 and len(rows_above[0]) == n_fields
        if names_above_units and is_units_row(rows_above[-1]):
            headers = headers_from_rows(rows_above[0], rows_above[1])
            return Dialect(sep, decimal, n_fields, first, headers, above[-2])
        return Dialect(sep, decimal, n_fields, first, headers_from_rows(rows_above[-1]), above[-1])
    return Dialect(sep, decimal, n_fields, first, None, None)
