"""Numbers as a clinician reads them: fixed significant digits, k in scientific notation."""

from __future__ import annotations

import math

DASH = "—"


def format_number(value: float | None, digits: int = 3) -> str:
    """``value`` to ``digits`` significant figures, without a misleading trailing zero run."""
    if value is None or not math.isfinite(value):
        return DASH
    if value == 0:
        return "0"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(value))))
    return f"{value:.{decimals}f}"


def format_permeability(value_m2: float | None, digits: int = 3) -> str:
    """k in m² as ``1.48 × 10⁻¹³`` (the unit is printed by the caller)."""
    if value_m2 is None or not math.isfinite(value_m2):
        return DASH
    mantissa, exponent = f"{value_m2:.{digits - 1}e}".split("e")
    return f"{mantissa} × 10{_superscript(int(exponent))}"


_SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _superscript(exponent: int) -> str:
    return str(exponent).translate(_SUPERSCRIPTS)
