"""Which column is time, circumference and chamber pressure, from names or the mapping."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from estimator.errors import RecordingError
from estimator.io.header import ColumnHeader
from estimator.io.mapping import CHANNELS, MAP_EXAMPLE, ColumnMapping
from estimator.io.unit_names import require_unit

# Whole words; words of four letters or more also match as prefixes ("circ." "Zeitstempel").
_WORDS = {
    "time": ("time", "t", "zeit", "temps", "tiempo", "tempo"),
    "circumference": (
        "circumference",
        "circ",
        "umfang",
        "girth",
        "gauge",
        "strain",
        "perimeter",
        "circonference",
        "circonférence",
        "c",
        "dc",
        "δc",
    ),
    "pressure": ("pressure", "press", "cuff", "chamber", "druck", "p", "pression", "presión"),
}
# German compounds: "Uhrzeit", "Kammerdruck", "Beinumfang".
_INFIXES = {"time": ("zeit",), "pressure": ("druck",), "circumference": ("umfang",)}
_CHANGE_WORDS = ("change", "delta", "δ", "dc", "δc", "d", "diff", "änderung", "variation")
_TOKEN = re.compile(r"[^\W\d_]+")


@dataclass(frozen=True)
class ChannelColumn:
    """The file column chosen for a channel, with the unit the file or the mapping gives."""

    channel: str
    index: int
    header: ColumnHeader
    unit: str | None
    change_by_name: bool


def _tokens(label: str) -> list[str]:
    spaced = label.lower().replace("δ", " δ")
    return [word for word in _TOKEN.findall(spaced) if word]


def _matches(word: str, keyword: str) -> bool:
    return word == keyword or (len(keyword) >= 4 and word.startswith(keyword))


def channels_named(label: str) -> set[str]:
    """The channels whose usual names appear in ``label``."""
    words = _tokens(label)
    found = {
        channel
        for channel, keywords in _WORDS.items()
        if any(_matches(word, keyword) for word in words for keyword in keywords)
    }
    found |= {
        channel
        for channel, infixes in _INFIXES.items()
        if any(infix in word for word in words for infix in infixes)
    }
    return found


def says_change(label: str) -> bool:
    """True when the name says the circumference is a change from the start."""
    compact = label.lower().replace(" ", "")
    return compact.startswith(("δ", "dc")) or any(w in _CHANGE_WORDS for w in _tokens(label))


def _column_list(headers: Sequence[ColumnHeader]) -> str:
    return ", ".join(f"{i}: {h.name!r}" for i, h in enumerate(headers))


def _mapped_index(wanted: str | int, channel: str, headers: Sequence[ColumnHeader]) -> int:
    if isinstance(wanted, int):
        if wanted < len(headers):
            return wanted
        raise RecordingError(
            f"the mapping puts {channel} in column {wanted}, but the file has only "
            f"{len(headers)} columns ({_column_list(headers)})"
        )
    for i, header in enumerate(headers):
        if header.name.lower() == wanted.strip().lower():
            return i
    raise RecordingError(
        f"the mapping puts {channel} in column {wanted!r}, which is not in the file; "
        f"the columns are {_column_list(headers)}"
    )


def _detected_index(
    channel: str, headers: Sequence[ColumnHeader], named_by: Sequence[set[str]], taken: set[int]
) -> int | None:
    """The one free column whose name says ``channel`` alone (``named_by``: what each says)."""
    named = [i for i, says in enumerate(named_by) if i not in taken and says == {channel}]
    if len(named) > 1:
        names = ", ".join(repr(headers[i].name) for i in named)
        raise RecordingError(
            f"several columns look like {channel}: {names}; choose one with the mapping "
            f"(--map {channel}=COLUMN)"
        )
    return named[0] if named else None


def assign_channels(
    headers: Sequence[ColumnHeader], mapping: ColumnMapping
) -> dict[str, ChannelColumn]:
    """Time and circumference (required) and pressure (when present), with their units.

    Mapped columns are taken first; the others are recognised from their names.
    """
    mapped = {
        channel: _mapped_index(getattr(mapping, channel), channel, headers)
        for channel in CHANNELS
        if getattr(mapping, channel) is not None
    }
    taken = set(mapped.values())
    if len(taken) < len(mapped):
        raise RecordingError("the mapping puts two channels in the same column")
    chosen = dict(mapped)
    named_by = [channels_named(header.label) for header in headers]
    for channel in CHANNELS:
        if channel not in chosen:
            index = _detected_index(channel, headers, named_by, taken)
            if index is not None:
                chosen[channel] = index
                taken.add(index)
    for channel in ("time", "circumference"):
        if channel not in chosen:
            raise RecordingError(
                f"no {channel} column found among the columns {_column_list(headers)}; "
                f"name it with the mapping (e.g. --map {MAP_EXAMPLE})"
            )
    return {
        channel: _channel_column(channel, index, headers[index], mapping)
        for channel, index in chosen.items()
    }


def _channel_column(
    channel: str, index: int, header: ColumnHeader, mapping: ColumnMapping
) -> ChannelColumn:
    unit = getattr(mapping, f"{channel}_unit")
    if unit is None and header.unit is not None:
        unit = require_unit(channel, header.unit, header.name)
    return ChannelColumn(channel, index, header, unit, says_change(header.label))
