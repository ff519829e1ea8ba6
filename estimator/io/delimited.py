"""CSV, TSV and semicolon-separated exports with a header row."""

from __future__ import annotations

from estimator.errors import RecordingError
from estimator.io.cells import read_cells
from estimator.io.dialect import sniff_dialect
from estimator.io.header import ColumnHeader
from estimator.io.sniff import HEAD_BYTES, Source, decode_head, text_encoding
from estimator.io.table import RawTable, RowLocator

_SEP_NAMES = {"\t": "tab", ";": "semicolon", ",": "comma"}


def _unnamed(n_fields: int) -> tuple[ColumnHeader, ...]:
    return tuple(ColumnHeader(f"column {i}", f"column {i}", None) for i in range(n_fields))


def read_delimited(source: Source, *, has_mapping: bool) -> RawTable:
    """Sniff the dialect from the head, then parse the whole file in one pass."""
    encoding = text_encoding(source.head)
    text = decode_head(source.head, encoding, complete=len(source.head) < HEAD_BYTES)
    dialect = sniff_dialect(text, source.name)
    headers = dialect.headers
    if headers is None:
        if not has_mapping:
            raise RecordingError(
                f"{source.name}: no header row naming the channels above the first data row "
                f"(line {dialect.first_data_line + 1}); name the columns by position with the "
                "mapping (e.g. --map time=0:s,circumference=1:mm)"
            )
        headers = _unnamed(dialect.n_fields)
    frame = read_cells(
        source.stream(),
        name=source.name,
        sep=dialect.sep,
        decimal=dialect.decimal,
        skiprows=dialect.first_data_line,
        n_fields=dialect.n_fields,
        encoding=encoding,
    )
    header_where = (
        f"header on line {dialect.header_line + 1}"
        if dialect.header_line is not None
        else "no header"
    )
    description = (
        f"delimited text ({_SEP_NAMES[dialect.sep]}-separated, decimal {dialect.decimal!r}, "
        f"{header_where}, encoding {encoding})"
    )
    rows = RowLocator((0,), (dialect.first_data_line + 1,))
    return RawTable(headers, frame, rows, description, dialect.decimal)
