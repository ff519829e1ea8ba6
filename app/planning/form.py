"""The plan page's form: up to three regimens side by side, read into a PlanCreate.

Each regimen n has the fields ``r{n}_name``, ``r{n}_mode``, ``r{n}_widths_mm`` and
``r{n}_pressures_mmhg`` (comma-separated, distal first), ``r{n}_inflation_s``,
``r{n}_hold_s``, ``r{n}_deflation_s``, ``r{n}_pause_s`` and ``r{n}_session_min``; a
regimen whose name is blank is left out. A new plan starts from the regimen recorded on
the patient's latest visit.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from app.planning.schemas import MAX_REGIMENS, PlanCreate

TIMES = ("inflation_s", "hold_s", "deflation_s", "pause_s", "session_min")
DEFAULT_WIDTH_MM = 60.0
DEFAULT_PAUSE_S = 30.0


class PlanFormError(ValueError):
    def __init__(self, errors: dict[str, str]):
        super().__init__("; ".join(errors.values()))
        self.errors = errors


def _numbers(text: str) -> list[float]:
    return [float(part) for part in text.replace(";", ",").split(",") if part.strip()]


def _regimen(form: Mapping[str, str], n: int) -> dict[str, Any]:
    widths = _numbers(form.get(f"r{n}_widths_mm", ""))
    pressures = _numbers(form.get(f"r{n}_pressures_mmhg", ""))
    if len(widths) == 1 and len(pressures) > 1:
        widths = widths * len(pressures)
    if len(widths) != len(pressures):
        raise PlanFormError(
            {f"r{n}_widths_mm": "give one width per chamber pressure (or one for all)"}
        )
    return {
        "name": form.get(f"r{n}_name", "").strip(),
        "mode": form.get(f"r{n}_mode", "sequential"),
        "chambers": [
            {"width_mm": w, "pressure_mmhg": p} for w, p in zip(widths, pressures, strict=True)
        ],
        **{name: float(form.get(f"r{n}_{name}", "") or "nan") for name in TIMES},
    }


def plan_create(form: Mapping[str, str]) -> PlanCreate:
    """The request the form describes; PlanFormError names each bad field."""
    try:
        named = [n for n in range(1, MAX_REGIMENS + 1) if form.get(f"r{n}_name", "").strip()]
        regimens = [(n, _regimen(form, n)) for n in named]
    except ValueError as error:
        if isinstance(error, PlanFormError):
            raise
        raise PlanFormError({"form": f"every number must be a number ({error})"}) from None
    if not regimens:
        raise PlanFormError({"r1_name": "name at least one regimen"})
    body = {
        "leg": form.get("leg", "left"),
        "tissue": form.get("tissue", "reported"),
        "regimens": [r for _, r in regimens],
        "model": form.get("model", "finite"),
        "mesh": form.get("mesh", "default"),
    }
    try:
        return PlanCreate.model_validate(body)
    except ValidationError as invalid:
        errors = {}
        for e in invalid.errors():
            loc = e["loc"]
            if len(loc) >= 3 and loc[0] == "regimens" and isinstance(loc[1], int):
                name = f"r{regimens[loc[1]][0]}_{loc[2]}"
            else:
                name = str(loc[0]) if loc else "form"
            errors[name] = f"{'.'.join(str(part) for part in loc)}: {e['msg']}"
        raise PlanFormError(errors) from None


def initial_values(visit: Any | None) -> dict[str, str]:
    """The form's values: the first regimen from the visit's recorded IPC settings."""
    values = {"leg": "left", "tissue": "reported", "model": "finite", "mesh": "default"}
    if visit is None or not visit.ipc_pressures_mmhg:
        return values
    pressures = visit.ipc_pressures_mmhg
    mode = visit.ipc_mode if visit.ipc_mode in ("sequential", "gradient", "uniform") else ""
    values.update(
        r1_name="as at the latest visit",
        r1_mode=mode or "sequential",
        r1_widths_mm=f"{DEFAULT_WIDTH_MM:g}",
        r1_pressures_mmhg=", ".join(f"{p:g}" for p in pressures),
        r1_inflation_s=f"{visit.ipc_inflation_s or 5:g}",
        r1_hold_s=f"{visit.ipc_hold_s or 30:g}",
        r1_deflation_s=f"{visit.ipc_deflation_s or 5:g}",
        r1_pause_s=f"{DEFAULT_PAUSE_S:g}",
        r1_session_min=f"{visit.ipc_session_min or 45:g}",
    )
    return values
