"""The recording's report as one A4 page of PDF, in words a clinician uses (fpdf2).

Drawn in DejaVu Sans where the system has it (Debian's fonts-dejavu-core: every name,
μ and superscripts print as they are); otherwise in the PDF's built-in Helvetica, whose
Latin-1 holds no Greek or superscripts, which are then spelt out (µ, 10^-13).
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from fpdf import FPDF
from fpdf.enums import XPos, YPos

from app.analysis.headline import Headline
from app.exports.report import RecordingReport
from app.trends.schemas import LimbPoint
from app.web.numbers import format_number, format_permeability
from app.web.templates import local_time

FONT_DIR = Path("/usr/share/fonts/truetype/dejavu")
FONT_FILES = {"": FONT_DIR / "DejaVuSans.ttf", "B": FONT_DIR / "DejaVuSans-Bold.ttf"}
MARGIN_MM = 15.0
PAGE_BOTTOM_MM = 297.0 - MARGIN_MM
SIGNATURE_BLOCK_MM = 34.0  # kept free at the foot of the page for the method and signature
LINE_MM = 5.0
SIGNATURE_LINE = "Signature: " + "_" * 28 + "    Name: " + "_" * 20 + "    Date: " + "_" * 12

MU_WORDS = "Tissue stiffness (shear modulus μ)"
K_WORDS = "Fluid mobility (permeability k)"
METHOD_WORDS = (
    "Tissue stiffness is computed from the quick drop of the leg's circumference when the "
    "cuff is inflated (a model of the leg as an elastic tube); fluid mobility from the slow "
    "further decrease while the pressure is held, as tissue fluid is pressed out along the "
    "leg. Each value is given with its 95 % interval, which includes the uncertainty of the "
    "measured geometry and of the model's calibration."
)
# Spelt out where the built-in font has no glyph.
LATIN1_SPELLING = str.maketrans(
    {"μ": "µ", "₀": "0", "⁻": "^-", "−": "-", "–": "-", "—": "-", "÷": "/", "…": "..."}
    | {s: d for s, d in zip("⁰¹²³⁴⁵⁶⁷⁸⁹", "0123456789", strict=True)}
)


class ReportPage(FPDF):
    def __init__(self) -> None:
        super().__init__(orientation="P", unit="mm", format="A4")
        self.set_margins(MARGIN_MM, MARGIN_MM, MARGIN_MM)
        self.set_auto_page_break(False)  # one page: what does not fit is cut, and said so
        self.unicode = all(path.exists() for path in FONT_FILES.values())
        if self.unicode:
            for style, path in FONT_FILES.items():
                self.add_font("DejaVu", style, str(path))
        self.family = "DejaVu" if self.unicode else "Helvetica"
        self.add_page()

    def shown(self, text: str) -> str:
        if self.unicode:
            return text
        spelt = text.translate(LATIN1_SPELLING)
        # Superscript digits became "^-13"; a name outside Latin-1 keeps its other letters.
        return spelt.encode("latin-1", "replace").decode("latin-1")

    def style(self, size: float, bold: bool = False) -> None:
        self.set_font(self.family, "B" if bold else "", size)

    def line_of(self, text: str, *, size: float = 10, bold: bool = False, h: float = LINE_MM):
        self.style(size, bold)
        self.multi_cell(0, h, self.shown(text), align="L", new_x=XPos.LMARGIN, new_y=YPos.NEXT)

    def heading(self, text: str) -> None:
        self.ln(2)
        self.line_of(text, size=11, bold=True, h=6)

    def pair(self, label: str, value: str, *, label_mm: float = 72) -> None:
        self.style(10, bold=True)
        self.cell(label_mm, LINE_MM, self.shown(label))
        self.style(10)
        self.multi_cell(
            0, LINE_MM, self.shown(value), align="L", new_x=XPos.LMARGIN, new_y=YPos.NEXT
        )

    def rule(self) -> None:
        self.ln(1)
        self.line(MARGIN_MM, self.get_y(), 210 - MARGIN_MM, self.get_y())
        self.ln(1.5)


def kpa(value: float | None) -> str:
    return f"{format_number(value)} kPa"


def m2(value: float | None) -> str:
    return f"{format_permeability(value)} m²"


def mu_text(headline: Headline) -> str:
    if headline.mu_kpa is None:
        return "not determinable"
    text = kpa(headline.mu_kpa)
    if headline.mu_ci95_kpa:
        low, high = headline.mu_ci95_kpa
        text += f"  (95 % interval {format_number(low)} to {kpa(high)})"
    return text


def k_text(headline: Headline, reason: str | None = None) -> str:
    if headline.k_m2 is None:
        return "not determinable" + (f": {reason}" if reason else "")
    text = m2(headline.k_m2)
    if headline.k_ci95_m2:
        low, high = headline.k_ci95_m2
        text += f"  (95 % interval {format_permeability(low)} to {m2(high)})"
    return text


def signed(value: float | None, unit: str) -> str:
    if value is None:
        return "—"
    return f"{'+' if value > 0 else ''}{format_number(value)}{unit}"


def baseline_text(point: LimbPoint | None) -> str:
    if point is None:
        return "—"
    if point.mu_change_kpa is None and point.k_change_pct is None:
        return "not available"
    if point.mu_change_kpa == 0 and point.k_change_pct in (0, None):
        return "this visit is the leg's baseline (its first measured visit)"
    parts = [f"stiffness {signed(point.mu_change_kpa, ' kPa')}"]
    if point.mu_change_pct is not None:
        parts[0] += f" ({signed(point.mu_change_pct, ' %')})"
    parts.append(
        f"fluid mobility {signed(point.k_change_pct, ' %')}"
        if point.k_change_pct is not None
        else "fluid mobility not comparable"
    )
    return ", ".join(parts) + " since the leg's first measured visit"


def other_leg_text(report: RecordingReport) -> str:
    other = report.other_leg
    if other is None:
        return "the other leg was not measured at this visit"
    state = "affected" if other.affected else "not affected"
    text = f"{other.limb.value} leg ({state}): {kpa(other.mu_kpa)}, {m2(other.k_m2)}"
    if report.ratio is not None:
        text += (
            f"; affected ÷ unaffected: stiffness {format_number(report.ratio.mu_ratio)}, "
            f"fluid mobility {format_number(report.ratio.k_ratio)}"
        )
    return text


def when(moment: datetime, offset_min: int) -> str:
    return local_time(moment, offset_min)


def render_report(report: RecordingReport) -> bytes:
    """The report as the bytes of a one-page A4 PDF."""
    page = ReportPage()
    patient, visit, recording, run = report.patient, report.visit, report.recording, report.run
    page.set_title(f"Chamber test report {patient.study_code}")
    page.line_of(report.clinic_name, size=15, bold=True, h=7)
    state = "affected" if recording.affected else "not affected"
    page.line_of(f"Chamber test of the {recording.limb} leg ({state})", size=12, bold=True, h=6)
    page.rule()

    if report.identified:
        page.pair("Patient", patient.name)
        page.pair("Hospital number", patient.hospital_number or "—")
        page.pair(
            "Date of birth", patient.date_of_birth.isoformat() if patient.date_of_birth else "—"
        )
        page.pair("Study code", patient.study_code)
    else:
        page.pair("Patient (pseudonymous)", f"study code {patient.study_code}")
    gauge = (
        f", gauge {format_number(recording.gauge_site_cm)} cm above the malleolus"
        if recording.gauge_site_cm is not None
        else ""
    )
    page.pair("Visit", f"{when(visit.visit_at, visit.visit_utc_offset_min)} (local time){gauge}")
    page.pair(
        "Printed",
        f"{report.printed_at.strftime('%Y-%m-%d %H:%M')} UTC by {report.printed_by}",
    )
    page.rule()

    found = report.stored.result
    calibrated = report.limb is not None and report.limb.source == "calibrated"
    # The values reported for the recording: a calibration's where a clinician chose one.
    reported = (
        Headline.model_validate(report.limb.model_dump())
        if calibrated and report.limb is not None
        else Headline(
            mu_kpa=found.mu_kpa,
            mu_ci95_kpa=found.mu_kpa_ci95,
            k_m2=found.k_m2,
            k_ci95_m2=found.k_m2_ci95,
        )
    )
    page.heading(
        "Result (this model's calibration, chosen as the reported value)"
        if calibrated
        else "Result (standard method)"
    )
    page.pair(MU_WORDS, mu_text(reported))
    page.pair(K_WORDS, k_text(reported, found.k_reason))
    page.pair("Compared with baseline", baseline_text(report.limb))
    page.pair("Other leg, same visit", other_leg_text(report))

    if report.course:
        page.heading(f"Course of the {recording.limb} leg")
        widths = (52.0, 64.0, 64.0)
        page.style(9, bold=True)
        for width, title in zip(
            widths, ("Visit", "Tissue stiffness μ", "Fluid mobility k"), strict=True
        ):
            page.cell(width, LINE_MM, page.shown(title))
        page.ln(LINE_MM)
        for item in report.course:
            page.style(9, bold=item.this_visit)
            cells = (
                when(item.visit_at, item.utc_offset_min)[:10]
                + (" (this visit)" if item.this_visit else ""),
                kpa(item.point.mu_kpa),
                m2(item.point.k_m2) if item.point.k_m2 is not None else "not determinable",
            )
            for width, text in zip(widths, cells, strict=True):
                page.cell(width, LINE_MM - 0.5, page.shown(text))
            page.ln(LINE_MM - 0.5)

    page.heading("Findings")
    findings = report.findings or [
        "No findings: the recording and every hold were analysed without remarks."
    ]
    for number, finding in enumerate(findings):
        if page.get_y() > PAGE_BOTTOM_MM - SIGNATURE_BLOCK_MM - 2 * LINE_MM:
            left = len(findings) - number
            page.line_of(f"… and {left} more (see the analysis page in chamberlab)", size=9)
            break
        page.line_of(f"• {finding}", size=9, h=4.5)

    page.set_y(PAGE_BOTTOM_MM - SIGNATURE_BLOCK_MM)
    page.rule()
    page.line_of(METHOD_WORDS, size=8, h=3.8)
    page.line_of(
        f"Analysis version: chamberlab estimator {run.estimator_version or '—'}, "
        f"analysis run {run.id}.",
        size=8,
        h=3.8,
    )
    page.ln(6)
    page.style(10)
    page.cell(0, LINE_MM, page.shown(SIGNATURE_LINE))
    return bytes(page.output())
