"""The charts of the patient page: μ and k per limb over visits, with the treatment, and the
affected ÷ unaffected ratios.

Each trend chart has one trace per limb (95 % intervals as error bars; a circle where the
standard value is reported, a diamond where a clinician chose a calibration's), a dashed
baseline line per limb (the limb's earliest measured visit) inside a band of the
baseline's 95 % interval, and the treatment periods as shaded bars behind them: the
treatment recorded at a visit was in effect since the previous visit, so it shades the
interval that ends at that visit; hovering a band shows the IPC settings, bandaging and
stockings. Two buttons switch between the reported values and the calibrated ones (the
latest succeeded calibration of each point's analysis: μ corrected for the skin, k at the
patient's own M); a point without a calibration is absent from the calibrated view, and a
view without any point says why it is empty. Dates are shown without times; a log axis
has its ticks printed in full.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from itertools import pairwise
from typing import Any

from app.core.units import MS_PER_S
from app.trends.schemas import LimbPoint, TrendRead, TrendVisit
from app.visits.treatment import treatment_lines
from app.web.charts import PALETTE, house_layout
from app.web.numbers import format_number, format_permeability

LIMB_COLOURS = {"left": PALETTE[0], "right": PALETTE[1]}
BAND_COLOURS = ("rgba(30, 107, 58, 0.13)", "rgba(122, 75, 0, 0.13)")
TREATMENT_TRACE = "Treatment since previous visit"


@dataclass(frozen=True)
class Quantity:
    """One charted quantity: how to read it from a limb point and how to print it."""

    key: str
    symbol: str
    title: str
    axis_title: str
    unit: str
    value: Callable[[LimbPoint], float | None]
    interval: Callable[[LimbPoint], tuple[float, float] | None]
    printed: Callable[[float | None], str]
    log_axis: bool
    view: str = "standard"  # which of the chart's two views shows it


MU = Quantity(
    key="mu",
    symbol="μ",
    title="Tissue stiffness (shear modulus μ) per visit",
    axis_title="μ (kPa)",
    unit="kPa",
    value=lambda p: p.mu_kpa,
    interval=lambda p: p.mu_ci95_kpa,
    printed=format_number,
    log_axis=False,
)
K = Quantity(
    key="k",
    symbol="k",
    title="Fluid mobility (permeability k) per visit",
    axis_title="k (m², log scale)",
    unit="m²",
    value=lambda p: p.k_m2,
    interval=lambda p: p.k_ci95_m2,
    printed=format_permeability,
    log_axis=True,
)


CALIBRATED = {
    "mu": dataclasses.replace(
        MU,
        key="mu_calibrated",
        symbol="μ calibrated",
        title="Tissue stiffness (shear modulus μ), calibrated",
        value=lambda p: p.calibrated.mu_kpa if p.calibrated else None,
        interval=lambda p: p.calibrated.mu_ci95_kpa if p.calibrated else None,
        view="calibrated",
    ),
    "k": dataclasses.replace(
        K,
        key="k_calibrated",
        symbol="k calibrated",
        title="Fluid mobility (permeability k), calibrated",
        value=lambda p: p.calibrated.k_m2 if p.calibrated else None,
        interval=lambda p: p.calibrated.k_ci95_m2 if p.calibrated else None,
        view="calibrated",
    ),
}
VIEW_LABELS = {"standard": "Reported values", "calibrated": "Calibrated values"}
# What a view without a single point says instead, in the middle of the plot.
EMPTY_VIEW = {
    "standard": "No {symbol} could be determined at any visit yet",
    "calibrated": "No calibrated values: no analysis of these visits<br>has been calibrated "
    "against the model (calibrate from<br>a recording's analysis page)",
}
SOURCE_WORDS = {"standard": "standard values", "calibrated": "calibrated values"}
SOURCE_SYMBOLS = {"standard": "circle", "calibrated": "diamond"}
DAY_MS = 86_400_000


def error_bars(plus: object, minus: object, colour: str) -> dict[str, object]:
    """Plotly's asymmetric error bars, drawn alike on every trend and ratio chart."""
    return {
        "type": "data",
        "symmetric": False,
        "array": plus,
        "arrayminus": minus,
        "color": colour,
        "thickness": 1.5,
        "width": 6,
    }


def local_moment(visit: TrendVisit) -> str:
    """The visit's wall-clock time as plotly reads a date axis value."""
    return _local(visit).strftime("%Y-%m-%d %H:%M")


def _local(visit: TrendVisit) -> datetime:
    return visit.visit_at.astimezone(timezone(timedelta(minutes=visit.visit_utc_offset_min)))


def limb_label(limb: str, affected: bool) -> str:
    return f"{limb} leg ({'affected' if affected else 'unaffected'})"


@dataclass(frozen=True)
class Period:
    start: TrendVisit
    end: TrendVisit
    lines: tuple[str, ...]


def treatment_periods(visits: list[TrendVisit]) -> list[Period]:
    """The shaded periods: from each visit to the next, the treatment the next one recorded.

    Consecutive periods with the same treatment are merged; periods without any treatment
    recorded are left unshaded. The treatment recorded at the first visit preceded the
    baseline, so it has no period on the chart.
    """
    periods: list[Period] = []
    for previous, visit in pairwise(visits):
        lines = tuple(treatment_lines(visit.treatment))
        if not lines:
            continue
        if periods and periods[-1].lines == lines and periods[-1].end.visit_id == previous.visit_id:
            periods[-1] = Period(periods[-1].start, visit, lines)
        else:
            periods.append(Period(previous, visit, lines))
    return periods


def _treatment_trace(periods: list[Period]) -> dict[str, Any]:
    """Bars on a hidden 0–1 axis behind the data: one shaded band per period."""
    starts = [local_moment(p.start) for p in periods]
    widths = [(_local(p.end) - _local(p.start)).total_seconds() * MS_PER_S for p in periods]
    texts = [
        f"<b>Treatment {local_moment(p.start)[:10]} → {local_moment(p.end)[:10]}</b><br>"
        + "<br>".join(p.lines)
        for p in periods
    ]
    return {
        "type": "bar",
        "name": TREATMENT_TRACE,
        "x": starts,
        "y": [1] * len(periods),
        "base": [0] * len(periods),
        "width": widths,
        "offset": [0] * len(periods),
        "yaxis": "y",
        "marker": {
            "color": [BAND_COLOURS[i % 2] for i in range(len(periods))],
            "line": {"width": 0},
        },
        "hovertext": texts,
        "hoverinfo": "text",
        "hoverlabel": {"align": "left"},
        "showlegend": bool(periods),
        "meta": {"role": "treatment"},
    }


def _limb_points(visits: list[TrendVisit], limb: str) -> list[tuple[TrendVisit, LimbPoint]]:
    return [(visit, point) for visit in visits for point in visit.limbs if point.limb == limb]


def _limb_traces(visits: list[TrendVisit], limb: str, quantity: Quantity) -> list[dict]:
    measured = [
        (visit, point)
        for visit, point in _limb_points(visits, limb)
        if quantity.value(point) is not None
    ]
    if not measured:
        return []
    affected = measured[-1][1].affected
    colour = LIMB_COLOURS.get(limb, PALETTE[2])
    x = [local_moment(visit) for visit, _ in measured]
    y = [quantity.value(point) for _, point in measured]
    plus: list[float | None] = []
    minus: list[float | None] = []
    texts = []
    for (visit, point), value in zip(measured, y, strict=True):
        interval = quantity.interval(point)
        if interval is None or value is None:
            plus.append(None)
            minus.append(None)
        else:
            plus.append(interval[1] - value)
            minus.append(value - interval[0])
        ci = (
            ""
            if interval is None
            else f"<br>95 % interval {quantity.printed(interval[0])} – "
            f"{quantity.printed(interval[1])} {quantity.unit}"
        )
        reported = (
            f"<br>reported: {SOURCE_WORDS[point.source]}" if quantity.view == "standard" else ""
        )
        texts.append(
            f"{limb_label(limb, point.affected)}<br>{local_moment(visit)[:10]}<br>"
            f"{quantity.symbol} = {quantity.printed(value)} {quantity.unit}{ci}{reported}"
        )
    points = {
        "type": "scatter",
        "mode": "lines+markers",
        "name": limb_label(limb, affected),
        "x": x,
        "y": y,
        "yaxis": "y2",
        "line": {"color": colour, "width": 2},
        "marker": {
            "color": colour,
            "size": 9,
            "symbol": [
                SOURCE_SYMBOLS[point.source if quantity.view == "standard" else "calibrated"]
                for _, point in measured
            ],
        },
        "error_y": error_bars(plus, minus, colour),
        "hovertext": texts,
        "hoverinfo": "text",
        "visible": quantity.view == "standard",
        "meta": {
            "role": _role("measurement", quantity),
            "limb": limb,
            "view": quantity.view,
            "sources": [point.source for _, point in measured],
        },
    }
    x_range = [local_moment(visits[0]), local_moment(visits[-1])]
    baseline_value = y[0]
    baseline = {
        "type": "scatter",
        "mode": "lines",
        "name": f"{limb} leg baseline ({local_moment(measured[0][0])[:10]})",
        "x": x_range,
        "y": [baseline_value, baseline_value],
        "yaxis": "y2",
        "line": {"color": colour, "width": 1.5, "dash": "dash"},
        "hovertext": [f"{limb} leg baseline: {quantity.printed(baseline_value)} {quantity.unit}"]
        * 2,
        "hoverinfo": "text",
        "visible": quantity.view == "standard",
        "meta": {"role": _role("baseline", quantity), "limb": limb, "view": quantity.view},
    }
    band = _baseline_band(limb, colour, x_range, quantity.interval(measured[0][1]), quantity)
    return [points, baseline, *band]


def _baseline_band(
    limb: str,
    colour: str,
    x_range: list[str],
    interval: tuple[float, float] | None,
    quantity: Quantity,
) -> list[dict[str, Any]]:
    """The baseline's 95 % interval as a shaded band across the chart: a later point outside
    it differs from the baseline by more than the baseline's own uncertainty (whether the
    change is beyond the combined uncertainty of both is said in words beside the chart)."""
    if interval is None:
        return []
    low, high = interval
    return [
        {
            "type": "scatter",
            "mode": "lines",
            "name": f"{limb} leg baseline, 95 % interval",
            "x": [x_range[0], x_range[1], x_range[1], x_range[0], x_range[0]],
            "y": [low, low, high, high, low],
            "yaxis": "y2",
            "fill": "toself",
            "fillcolor": _wash(colour),
            "line": {"width": 0},
            "hoverinfo": "text",
            "hovertext": f"{limb} leg baseline 95 % interval: {quantity.printed(low)} – "
            f"{quantity.printed(high)} {quantity.unit}",
            "visible": quantity.view == "standard",
            "meta": {"role": _role("baseline band", quantity), "limb": limb, "view": quantity.view},
        }
    ]


def _wash(colour: str) -> str:
    """A hex colour as a light translucent fill."""
    red, green, blue = (int(colour[i : i + 2], 16) for i in (1, 3, 5))
    return f"rgba({red}, {green}, {blue}, 0.12)"


def _role(role: str, quantity: Quantity) -> str:
    return role if quantity.view == "standard" else f"{quantity.view} {role}"


def _view_buttons(
    data: list[dict[str, Any]], titles: dict[str, str], notes: dict[str, list[dict[str, Any]]]
) -> list[dict[str, Any]]:
    """Buttons that show one view's traces (the treatment bands stay in both), its title,
    and its note where the view has no point to show."""

    def shown(view: str) -> list[bool]:
        return [trace["meta"].get("view", view) == view for trace in data]

    return [
        {
            "type": "buttons",
            "direction": "right",
            "showactive": True,
            "active": 0,
            "x": 1,
            "xanchor": "right",
            "y": 1.0,
            "yanchor": "bottom",
            "pad": {"b": 4},
            "buttons": [
                {
                    "label": label,
                    "method": "update",
                    "args": [
                        {"visible": shown(view)},
                        {"title.text": titles[view], "annotations": notes[view]},
                    ],
                }
                for view, label in VIEW_LABELS.items()
            ],
        }
    ]


def _empty_note(text: str) -> dict[str, Any]:
    return {
        "text": text,
        "xref": "paper",
        "yref": "paper",
        "x": 0.5,
        "y": 0.5,
        "showarrow": False,
        "font": {"size": 13, "color": "#4a5563"},
        "bgcolor": "rgba(255, 255, 255, 0.85)",
        "meta": {"role": "empty view"},
    }


def date_axis(visits: list[TrendVisit]) -> dict[str, Any]:
    """Visit dates without times, a tick at most once a day (visits a day apart would get
    half-day ticks, each printing the same date), padded so no point sits on the frame."""
    first, last = _local(visits[0]), _local(visits[-1])
    span_days = (last - first).total_seconds() / 86_400
    pad = timedelta(days=max(0.6, span_days * 0.04))
    axis: dict[str, Any] = {
        "type": "date",
        "tickformat": "%-d %b %Y",
        "hoverformat": "%-d %b %Y",
        "range": [
            (first - pad).strftime("%Y-%m-%d %H:%M"),
            (last + pad).strftime("%Y-%m-%d %H:%M"),
        ],
        "automargin": True,
        "nticks": 8,
    }
    if span_days <= 60:
        axis["dtick"] = DAY_MS * max(1, math.ceil(span_days / 6))
        axis["tick0"] = first.strftime("%Y-%m-%d")
    return axis


def log_ticks(values: list[float]) -> tuple[list[float], list[str]]:
    """Ticks of a log axis over ``values``: the decades when they span several, else
    1, 2 and 5 times them (1 to 9 on a very narrow range), each printed in full (plotly's
    own minor labels on a narrow range are crammed digits 2…9 without their power)."""
    positive = [v for v in values if v > 0 and math.isfinite(v)]
    if not positive:
        return [], []
    low, high = min(positive), max(positive)
    first, last = math.floor(math.log10(low)), math.ceil(math.log10(high))
    ticks: list[float] = []
    for mantissas in ((1,), (1, 2, 5), tuple(range(1, 10))):
        ticks = [
            m * 10.0**e
            for e in range(first - 1, last + 1)
            for m in mantissas
            if low / 1.5 <= m * 10.0**e <= high * 1.5
        ]
        if len(ticks) >= 3:
            break
    ticks = ticks[:: max(1, math.ceil(len(ticks) / 8))]
    return ticks, [format_permeability(t, digits=1) for t in ticks]


def _charted_values(data: list[dict[str, Any]]) -> list[float]:
    values: list[float] = []
    for trace in data:
        if trace["meta"].get("role") == "treatment":
            continue
        values += [v for v in trace["y"] if v is not None]
        error = trace.get("error_y")
        if error:
            for v, up, down in zip(trace["y"], error["array"], error["arrayminus"], strict=True):
                if up is not None and down is not None:
                    values += [v + up, v - down]
    return values


def trend_figure(trend: TrendRead, quantity: Quantity) -> dict[str, Any]:
    """The chart of ``quantity`` over the patient's visits (a plotly figure as a dict)."""
    visits = trend.visits
    layout = house_layout(title=quantity.title, x_title="Visit date", y_title=quantity.axis_title)
    y_axis = layout.pop("yaxis")
    layout["xaxis"] = {**layout["xaxis"], **date_axis(visits)}
    # Axis y holds the treatment bands (0–1, hidden); y2 the measurements, drawn over them.
    layout["yaxis"] = {"range": [0, 1], "visible": False, "fixedrange": True}
    # "auto": plotly would otherwise sync an overlaying axis's ticks to the hidden band axis.
    layout["yaxis2"] = {
        **y_axis,
        "overlaying": "y",
        "side": "left",
        "tickmode": "auto",
        "automargin": True,
        "title": {**y_axis["title"], "standoff": 12},
    }
    data = [_treatment_trace(treatment_periods(visits))]
    views = (quantity, CALIBRATED[quantity.key])
    notes: dict[str, list[dict[str, Any]]] = {}
    for shown in views:
        traces = [t for limb in ("left", "right") for t in _limb_traces(visits, limb, shown)]
        notes[shown.view] = (
            [] if traces else [_empty_note(EMPTY_VIEW[shown.view].format(symbol=quantity.symbol))]
        )
        data += traces
    if quantity.log_axis:
        tickvals, ticktext = log_ticks(_charted_values(data))
        layout["yaxis2"] |= {"type": "log", "exponentformat": "power"}
        if tickvals:
            layout["yaxis2"] |= {"tickmode": "array", "tickvals": tickvals, "ticktext": ticktext}
    layout["margin"]["l"] = 80
    layout["legend"] = {"orientation": "h", "y": -0.26, "yanchor": "top"}
    layout["annotations"] = notes["standard"]
    layout["updatemenus"] = _view_buttons(data, {q.view: q.title for q in views}, notes)
    return {"data": data, "layout": layout}


def has_measurements(trend: TrendRead) -> bool:
    return any(visit.limbs for visit in trend.visits)


RATIO_SERIES = (
    ("μ", "tissue stiffness (μ)", "mu_ratio", "mu_ratio_ci95", PALETTE[0]),
    ("k", "fluid mobility (k)", "k_ratio", "k_ratio_ci95", PALETTE[2]),
)
RATIO_TITLE = "Affected ÷ unaffected leg per visit"
RATIO_TICKS = (0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50)


def ratio_figure(trend: TrendRead) -> dict[str, Any] | None:
    """The affected ÷ unaffected ratios of μ and k over the visits that measured both legs,
    with their 95 % intervals, on a log axis around 1 (the legs alike); None without any."""
    visits = [v for v in trend.visits if v.affected_to_unaffected is not None]
    if not visits:
        return None
    layout = house_layout(title=RATIO_TITLE, x_title="Visit date", y_title="ratio (log scale)")
    layout["xaxis"] |= date_axis(visits)
    layout["yaxis"] |= {"type": "log", "automargin": True}
    layout["legend"] = {"orientation": "h", "y": -0.26, "yanchor": "top"}
    data: list[dict[str, Any]] = []
    values: list[float] = [1.0]
    for symbol, words, key, ci_key, colour in RATIO_SERIES:
        x, y, plus, minus, texts = [], [], [], [], []
        for visit in visits:
            ratios = visit.affected_to_unaffected
            value = getattr(ratios, key)
            if value is None:
                continue
            interval = getattr(ratios, ci_key)
            x.append(local_moment(visit))
            y.append(value)
            plus.append(None if interval is None else interval[1] - value)
            minus.append(None if interval is None else value - interval[0])
            values += [value, *(interval or ())]
            ci = (
                ""
                if interval is None
                else f"<br>95 % interval {format_number(interval[0])} – "
                f"{format_number(interval[1])}"
            )
            texts.append(f"{local_moment(visit)[:10]}<br>{symbol} ratio {format_number(value)}{ci}")
        if not x:
            continue
        data.append(
            {
                "type": "scatter",
                "mode": "lines+markers",
                "name": f"{words} ratio",
                "x": x,
                "y": y,
                "line": {"color": colour, "width": 2},
                "marker": {"color": colour, "size": 9},
                "error_y": error_bars(plus, minus, colour),
                "hovertext": texts,
                "hoverinfo": "text",
                "meta": {"role": f"{symbol} ratio"},
            }
        )
    x_range = [local_moment(visits[0]), local_moment(visits[-1])]
    data.append(
        {
            "type": "scatter",
            "mode": "lines",
            "name": "legs alike (ratio 1)",
            "x": x_range,
            "y": [1, 1],
            "line": {"color": "#4a5563", "width": 1.2, "dash": "dot"},
            "hoverinfo": "skip",
            "meta": {"role": "parity"},
        }
    )
    ticks = [t for t in RATIO_TICKS if min(values) / 1.3 <= t <= max(values) * 1.3]
    if len(ticks) >= 2:
        layout["yaxis"] |= {
            "tickmode": "array",
            "tickvals": ticks,
            "ticktext": [f"{t:g}" for t in ticks],
        }
    return {"data": data, "layout": layout}
