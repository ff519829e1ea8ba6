"""Known chamber-test signals and the files acquisition software would write for them."""

from __future__ import annotations

import struct
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import openpyxl

MM_PER_MMHG = 0.5  # undrained circumference drop per mmHg (25 mm at 50 mmHg)


@dataclass(frozen=True)
class Trace:
    """A recording as the truth: time in s, circumference in mm, pressure in mmHg."""

    t_s: np.ndarray
    circumference_mm: np.ndarray
    pressure_mmhg: np.ndarray


def chamber_trace(
    *,
    duration_s: float = 200.0,
    rate_hz: float = 10.0,
    baseline_mm: float = 400.0,
    pulse_mm: float = 0.0,
    hold_mmhg: float = 50.0,
    ramp_s: float = 5.0,
    start_s: float = 0.0,
) -> Trace:
    """One hold: inflation at 30 s over ``ramp_s``, held to 150 s, then deflation.

    The circumference follows the pressure (undrained drop), creeps down
    during the hold, and carries an arterial pulse at 1.2 Hz.
    """
    t_s = start_s + np.arange(round(duration_s * rate_hz)) / rate_hz
    since = t_s - start_s
    rise = np.clip((since - 30.0) / ramp_s, 0.0, 1.0)
    fall = np.clip((since - 150.0) / ramp_s, 0.0, 1.0)
    pressure = hold_mmhg * (rise - fall)
    creep = 0.01 * np.clip(since - 30.0 - ramp_s, 0.0, 150.0 - 30.0 - ramp_s)
    pulse = pulse_mm * np.sin(2 * np.pi * 1.2 * since)
    circumference = baseline_mm - MM_PER_MMHG * pressure - creep * (1 - fall) + pulse
    return Trace(t_s, circumference, pressure)


def cells(values: np.ndarray, decimal: str = ".", digits: int = 4) -> list[str]:
    text = [f"{value:.{digits}f}" for value in values]
    return [cell.replace(".", ",") for cell in text] if decimal == "," else text


def write_delimited(
    path: Path,
    names: Sequence[str],
    columns: Sequence[Sequence[str]],
    *,
    sep: str = ",",
    preamble: Sequence[str] = (),
    units: Sequence[str] | None = None,
    encoding: str = "utf-8",
) -> Path:
    lines = [*preamble, sep.join(names)]
    if units is not None:
        lines.append(sep.join(units))
    lines += [sep.join(row) for row in zip(*columns, strict=True)]
    path.write_bytes(("\n".join(lines) + "\n").encode(encoding))
    return path


def labchart_block(
    titles: Sequence[str],
    units: Sequence[str],
    columns: Sequence[Sequence[str]],
    *,
    interval_s: float,
    excel_day: float | None = None,
    time_cells: Sequence[str] | None = None,
) -> list[str]:
    """The lines of one LabChart text-export block: header block, then the data rows."""
    header = [f"Interval=\t{interval_s:g} s"]
    if excel_day is not None:
        header.append(f"ExcelDateTime=\t{excel_day:.10f}\t13/12/2026 09:00:00.000000")
    header += [
        "TimeFormat=\tStartOfBlock",
        "DateFormat=\t",
        "ChannelTitle=\t" + "\t".join(titles),
        "Range=\t" + "\t".join("10.000 V" for _ in titles),
        "UnitName=\t" + "\t".join(units),
        "TopValue=\t" + "\t".join("*" for _ in titles),
        "BottomValue=\t" + "\t".join("*" for _ in titles),
    ]
    body = list(zip(*columns, strict=True))
    if time_cells is not None:
        body = [(time, *row) for time, row in zip(time_cells, body, strict=True)]
    return header + ["\t".join(row) for row in body]


def write_xlsx(path: Path, rows: Sequence[Sequence[object]]) -> Path:
    workbook = openpyxl.Workbook()
    sheet = workbook.active
    for row in rows:
        sheet.append(list(row))
    workbook.save(path)
    return path


def write_zip_bomb(path: Path, declared_bytes: int = 0xF000_0000) -> Path:
    """A workbook-shaped zip whose sheet declares ``declared_bytes`` once uncompressed.

    The size fields of the local and central headers are patched, so the
    archive stays tiny; the reader must refuse it from the declaration alone.
    """
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("xl/workbook.xml", "<workbook/>")
        archive.writestr("xl/worksheets/sheet1.xml", " " * 1024)
    data = bytearray(path.read_bytes())
    size = struct.pack("<I", declared_bytes)
    name = b"xl/worksheets/sheet1.xml"
    local = data.find(name)
    central = data.find(name, local + 1)
    # The name follows the 30-byte local and the 46-byte central header.
    for start, offset in ((local - 30, 22), (central - 46, 24)):
        data[start + offset : start + offset + 4] = size
    path.write_bytes(bytes(data))
    return path
