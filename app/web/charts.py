"""Plotly figures for the pages: one house style, and JSON that is safe inside an HTML page.

Figures are built with plotly.py on the server and drawn by the bundled plotly.js
(``frontend/static/js/app.js`` reads them from ``<script type="application/json">``).
"""

from __future__ import annotations

import json
from typing import Any

import plotly.graph_objects as go
from markupsafe import Markup

FONT = "system-ui, -apple-system, Segoe UI, Roboto, Helvetica Neue, Arial, sans-serif"
PALETTE = ("#1d4f7a", "#c0392b", "#1e6b3a", "#7a4b00", "#5b3f8c", "#4a5563")

# Characters that could end the <script> element or open a comment inside it.
_SCRIPT_ESCAPES = {ord("<"): "\\u003c", ord(">"): "\\u003e", ord("&"): "\\u0026"}


def house_layout(*, title: str, x_title: str, y_title: str, height: int = 420) -> dict[str, Any]:
    """The layout every chart starts from: a title, axis titles with units, readable fonts."""
    return {
        "title": {"text": title, "x": 0, "xanchor": "left", "font": {"size": 16}},
        "font": {"family": FONT, "size": 13, "color": "#1b2430"},
        "colorway": list(PALETTE),
        "height": height,
        "margin": {"l": 70, "r": 30, "t": 60, "b": 60},
        "paper_bgcolor": "#ffffff",
        "plot_bgcolor": "#ffffff",
        "xaxis": {"title": {"text": x_title}, "gridcolor": "#e3e8ee", "zeroline": False},
        "yaxis": {"title": {"text": y_title}, "gridcolor": "#e3e8ee", "zeroline": False},
        "legend": {"orientation": "h", "y": -0.2},
        "hovermode": "closest",
    }


def figure_json(figure: go.Figure | dict[str, Any]) -> Markup:
    """The figure as JSON that cannot break out of the ``<script>`` element holding it.

    Patient-entered text (notes, treatment names) can reach hover labels; escaping
    ``<``, ``>`` and ``&`` keeps it data, never markup. NaN and infinities (a gap in a
    line) become null; the figure is walked for them only when the plain encoding shows
    one (walking every figure cost the patient page more than encoding it).
    """
    data = figure.to_plotly_json() if isinstance(figure, go.Figure) else figure
    text = json.dumps(data, cls=_PlotlyEncoder, separators=(",", ":"))
    if _NON_FINITE in text or _INFINITE in text:  # or a text that reads so: walked alike
        text = json.dumps(
            _nan_to_none(data), cls=_PlotlyEncoder, separators=(",", ":"), allow_nan=False
        )
    return Markup(text.translate(_SCRIPT_ESCAPES))


# How json writes a float that JSON has no number for (NaN, Infinity, -Infinity).
_NON_FINITE, _INFINITE = "NaN", "Infinity"


class _PlotlyEncoder(json.JSONEncoder):
    """numpy arrays and scalars as plain JSON, NaN in them as null."""

    def default(self, value: Any) -> Any:
        tolist = getattr(value, "tolist", None)
        if callable(tolist):
            return _nan_to_none(tolist())
        return super().default(value)


def _nan_to_none(value: Any) -> Any:
    if isinstance(value, float):
        return None if value != value or value in (float("inf"), float("-inf")) else value
    if isinstance(value, dict):
        return {key: _nan_to_none(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_nan_to_none(item) for item in value]
    return value
