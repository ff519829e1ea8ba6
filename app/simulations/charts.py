"""The measured-versus-simulated chart: the circumference change the gauge recorded and the
one the model predicts at the gauge, on the recording's time axis, each hold shaded."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from app.analysis.charts import hold_label, hold_shape
from app.recordings.signal import S_PER_MIN
from app.web.charts import PALETTE, house_layout

SIMULATED_COLOUR = PALETTE[1]


@dataclass(frozen=True)
class ShadedHold:
    """An analysed hold as the analysis stored it (times in s on the recording's clock)."""

    index: int
    pressure_mmhg: float
    t_inflate_s: float
    t_release_s: float


def analysed_holds(analysis_result: dict[str, Any]) -> list[ShadedHold]:
    return [
        ShadedHold(c["index"], c["pressure_mmhg"], c["t_inflate_s"], c["t_release_s"])
        for c in analysis_result.get("cycles", [])
    ]


def comparison_figure(
    check: dict[str, Any], holds: list[ShadedHold], *, title: str, height: int = 420
) -> dict[str, Any]:
    """Both curves from the stored check (already decimated for drawing), holds shaded."""
    series = check["series"]
    minutes = [t / S_PER_MIN for t in series["t_s"]]
    layout = house_layout(
        title=title, x_title="Time (min)", y_title="Circumference change (mm)", height=height
    )
    layout["shapes"] = [hold_shape(hold) for hold in holds]
    layout["annotations"] = [hold_label(hold) for hold in holds]
    layout["legend"] = {"orientation": "h", "x": 0, "y": -0.25, "yanchor": "top"}
    layout["margin"] = {**layout["margin"], "b": 90}
    layout["hovermode"] = "x unified"
    data = [
        {
            "type": "scatter",
            "mode": "lines",
            "name": "Measured (mm)",
            "x": minutes,
            "y": series["measured_circumference_change_mm"],
            "line": {"color": PALETTE[0], "width": 1.2},
            "hovertemplate": "%{y:.2f} mm<extra>measured</extra>",
        },
        {
            "type": "scatter",
            "mode": "lines",
            "name": "Simulated at the gauge (mm)",
            "x": minutes,
            "y": series["simulated_circumference_change_mm"],
            "line": {"color": SIMULATED_COLOUR, "width": 2},
            "hovertemplate": "%{y:.2f} mm<extra>simulated</extra>",
        },
    ]
    return {"data": data, "layout": layout}
