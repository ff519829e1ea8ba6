"""The plan's chart: cumulative expressed volume against time, one line per regimen."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from app.web.charts import house_layout


def cumulative_figure(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """From each stored regimen result's decimated ``cumulative`` curve."""
    data = [
        {
            "type": "scatter",
            "mode": "lines",
            "name": r["name"],
            "x": r["cumulative"]["t_min"],
            "y": r["cumulative"]["volume_ml"],
        }
        for r in results
        if r.get("cumulative")
    ]
    layout = house_layout(
        title="Fluid expressed over the session (model prediction)",
        x_title="Time (min)",
        y_title="Cumulative expressed volume (mL)",
    )
    # the legend below the plot inside the figure's height, as the other charts keep it
    layout["legend"] = {"orientation": "h", "x": 0, "y": -0.25, "yanchor": "top"}
    layout["margin"] = {**layout["margin"], "b": 90}
    return {"data": data, "layout": layout}
