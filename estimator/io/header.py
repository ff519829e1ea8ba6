"""Column headers: a channel label and the unit written with it."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from estimator.io.unit_names import is_unit_text

# "Name [unit]", "Name (unit)", "Name {unit}" with the unit in the last brackets.
_BRACKETED = re.compile(r"^(?P<label>.*?)\s*[\[({](?P<unit>[^\[\](){}]*)[\])}]\s*$")
_SEPARATORS = "/_, "


@dataclass(frozen=True)
class ColumnHeader:
    """One column as the file names it: ``name`` in full, split into label and unit."""

    name: str
    label: str
    unit: str | None


def split_header(name: str, unit: str | None = None) -> ColumnHeader:
    """Split ``name`` into label and unit, unless the file gives the unit separately."""
    name = name.strip().strip('"').strip()
    if unit is not None and unit.strip():
        return ColumnHeader(name, name, unit.strip())
    match = _BRACKETED.match(name)
    if match and match["label"] and _looks_like_unit(match["unit"]):
        return ColumnHeader(name, match["label"], match["unit"].strip() or None)
    return _split_suffixed(name)


def _looks_like_unit(text: str) -> bool:
    """Brackets hold a unit when it is a known one or a short symbol ("psi", "V");
    longer words are a description ("right leg") and stay in the label."""
    text = text.strip()
    return is_unit_text(text) or (len(text) <= 6 and " " not in text)


def _split_suffixed(name: str) -> ColumnHeader:
    """ "Zeit/s", "time_s", "Pressure mm Hg", "dC%": the longest known unit after a separator."""
    for i, char in enumerate(name):
        if char in _SEPARATORS or char == "%":
            label = name[:i].strip(_SEPARATORS)
            unit = name[i:] if char == "%" else name[i + 1 :]
            if label and is_unit_text(unit):
                return ColumnHeader(name, label, unit.strip())
    return ColumnHeader(name, name, None)


def _bare_unit(cell: str) -> str:
    return cell.strip().strip('"').strip("[]()")


def is_units_row(fields: Sequence[str]) -> bool:
    """True for a row under the names that holds only units (blank for a unitless column)."""
    cells = [_bare_unit(cell) for cell in fields]
    return any(cells) and all(not cell or is_unit_text(cell) for cell in cells)


def headers_from_rows(
    names: Sequence[str], units: Sequence[str] | None = None
) -> tuple[ColumnHeader, ...]:
    """Headers from a row of names and, when the file has one, a row of units below it."""
    if units is None:
        return tuple(split_header(name) for name in names)
    padded = list(units) + [""] * (len(names) - len(units))
    return tuple(
        split_header(name, _bare_unit(unit)) for name, unit in zip(names, padded, strict=False)
    )
