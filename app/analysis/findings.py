"""The estimator's findings in a clinician's words: one mapping from a finding's code to what
was seen and what it means for the numbers, and the details (hold, time, size) it quotes.

Pages and reports read findings through ``shown_findings`` so that a code is worded once.
A code this mapping does not know (a later estimator's) is still shown, with the sentence
the estimator wrote: a finding is never dropped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from app.analysis.result import StoredAnalysis, StoredFinding
from app.web.numbers import format_number, format_permeability
from estimator.flags import minutes_seconds


@dataclass(frozen=True)
class Wording:
    """What a code means: what was seen (``seen``) and what that does to the result."""

    seen: str
    meaning: str


WORDS: dict[str, Wording] = {
    "starts_loaded": Wording(
        "incomplete hold: no baseline before it",
        "the recording starts while the cuff is already inflated, so the hold gives no μ or k",
    ),
    "truncated": Wording(
        "incomplete hold: never released",
        "the recording ends before the cuff is deflated, so the hold gives no μ or k",
    ),
    "gap": Wording(
        "incomplete hold: cut by a gap in the recording",
        "samples are missing inside the hold, so it gives no μ or k",
    ),
    "not_split": Wording(
        "hold too short to analyse",
        "the hold is too short, or has too few samples, to separate the fast drop from the "
        "slow creep; it gives no μ or k",
    ),
    "no_drop": Wording(
        "no drop under load",
        "the leg did not get smaller when the cuff was inflated; the hold gives no number",
    ),
    "short_hold": Wording(
        "short hold",
        "the hold is shorter than the protocol asks; its numbers stand but are less certain",
    ),
    "mu_out_of_range": Wording(
        "tissue stiffness outside the physiological range",
        "this value is not used as the result; check the leg's measurements and the recording",
    ),
    "k_out_of_range": Wording(
        "fluid mobility outside the physiological range",
        "this value is not used as the result; check the leg's measurements and the recording",
    ),
    "step": Wording(
        "sudden step in the circumference",
        "a slip of the gauge or a movement of the leg; the step was taken out before the numbers "
        "were worked out",
    ),
    "drift": Wording(
        "gauge drift",
        "the gauge reading wanders slowly; its drift was measured while the cuff was deflated "
        "and taken out",
    ),
    "drift_large": Wording(
        "large gauge drift",
        "the gauge drifts fast: check that it is fixed firmly and at a steady temperature",
    ),
    "drift_dominates": Wording(
        "drift too large to separate from creep",
        "the gauge drift during the hold is as large as the slow creep, so the hold gives no "
        "fluid mobility k",
    ),
    "drift_inconsistent": Wording(
        "uneven drift",
        "the leg changes between holds more than one smooth drift explains (still recovering, "
        "or moving); the uncertainty was widened",
    ),
    "drift_unknown": Wording(
        "drift not measurable",
        "there is no long enough pause without load to measure the gauge drift; none was taken out",
    ),
    "no_initial_baseline": Wording(
        "no initial baseline",
        "the recording has no rest before the first hold, so each fast drop is measured from "
        "its own hold's start; the stiffness of later holds reads high",
    ),
    "recovery_incomplete": Wording(
        "leg still recovering",
        "the leg had not returned to its size by the end of the pause",
    ),
    "rising": Wording(
        "circumference rises under load",
        "the leg gets larger during the hold: this is not fluid being pressed out",
    ),
    "creep_not_linear": Wording(
        "creep not linear",
        "the slow creep speeds up or slows down during the hold; k uses its average rate",
    ),
    "artefacts": Wording(
        "movement artefacts left out",
        "outlying points were left out when the creep was measured",
    ),
    "noisier_hold": Wording(
        "noisier hold",
        "this hold is much noisier than the others; its uncertainty is its own",
    ),
    "no_creep": Wording(
        "no creep",
        "no hold shows a slow creep that stands out from the noise, so the fluid mobility k is "
        "not determinable",
    ),
    "near_detection_limit": Wording(
        "near the detection limit",
        "the slow creep that k rests on is barely larger than the noise; k may read too high",
    ),
    "gauge_mismatch": Wording(
        "gauge and tape measure disagree",
        "the recorded circumference differs from the tape measure: check the circumference "
        "entered or the recording's units",
    ),
    "protocol_mismatch": Wording(
        "fewer holds than the protocol",
        "the recording has fewer holds than the protocol lists; the first ones were used",
    ),
    "recording_repair": Wording(
        "file repaired",
        "the reader filled in missing samples or removed spikes",
    ),
}

SEVERITY_WORDS = {
    "excluded": "gives no number",
    "caution": "worth a look",
    "note": "for information",
}


def _percent(value: float) -> str:
    return f"{100 * value:+.0f} %"


# What a finding's ``value`` is, per code (the estimator's flags.py), in words.
VALUE_WORDS: dict[str, Callable[[float], str]] = {
    "short_hold": lambda v: f"hold lasts {format_number(v)} s",
    "gap": lambda v: f"gap of {format_number(v)} s",
    "creep_not_linear": lambda v: f"creep rate changes by {_percent(v)} across the hold",
    "artefacts": lambda v: f"{v:.0f} points left out",
    "noisier_hold": lambda v: f"{format_number(v)} times noisier than the others",
    "drift": lambda v: f"uncertainty ± {format_number(v)} mm/min",
    "mu_out_of_range": lambda v: f"μ = {format_number(v)} kPa",
    "k_out_of_range": lambda v: f"k = {format_permeability(v)} m²",
    "near_detection_limit": lambda v: f"creep {format_number(v)} standard errors above the noise",
}


# What a finding's ``size_mm`` is, where it is not the size of what was seen.
SIZE_WORDS = {"drift_dominates": "drift over the hold"}
# What a finding's ``time_s`` marks, where it is not the moment of what was seen.
TIME_WORDS = {"starts_loaded": "released at", "truncated": "the recording ends at"}


@dataclass(frozen=True)
class ShownFinding:
    """A finding as a page shows it."""

    code: str
    severity: str | None
    severity_words: str
    seen: str
    meaning: str
    message: str
    where: str
    details: tuple[str, ...]
    known: bool


def finding_details(finding: StoredFinding) -> tuple[str, ...]:
    """The numbers the finding quotes, in words: time, size, rate and its own value."""
    details = []
    if finding.time_s is not None:
        moment = TIME_WORDS.get(finding.code, "at")
        details.append(f"{moment} {minutes_seconds(finding.time_s)} into the recording")
    if finding.size_mm is not None:
        details.append(f"{SIZE_WORDS.get(finding.code, 'size')} {finding.size_mm:+.2f} mm")
    if finding.rate_mm_per_min is not None:
        details.append(f"rate {finding.rate_mm_per_min:+.3f} mm/min")
    if finding.value is not None and finding.code in VALUE_WORDS:
        details.append(VALUE_WORDS[finding.code](finding.value))
    return tuple(details)


def shown_finding(finding: StoredFinding, where: str) -> ShownFinding:
    """``finding`` in words; ``where`` names the hold it concerns (or the whole test)."""
    wording = WORDS.get(finding.code)
    return ShownFinding(
        code=finding.code,
        severity=finding.severity,
        severity_words=SEVERITY_WORDS.get(finding.severity or "", "finding"),
        seen=wording.seen if wording else finding.code.replace("_", " "),
        meaning=wording.meaning if wording else finding.message,
        message=finding.message,
        where=where,
        details=finding_details(finding),
        known=wording is not None,
    )


def hold_words(stored: StoredAnalysis, index: int | None) -> str:
    """``"hold 2, 80 mmHg"``, or ``"the whole test"``."""
    if index is None:
        return "the whole test"
    cycle = stored.cycle(index)
    pressure = cycle.pressure_mmhg if cycle is not None else _excluded_pressure(stored, index)
    return f"hold {index + 1}" + (f", {pressure:.0f} mmHg" if pressure is not None else "")


def _excluded_pressure(stored: StoredAnalysis, index: int) -> float | None:
    return next((h.pressure_mmhg for h in stored.excluded_holds if h.index == index), None)


def all_findings(stored: StoredAnalysis) -> list[StoredFinding]:
    """Every finding of a result, once: the test's, the headline's, each cycle's, each
    excluded hold's reason and why k is not determinable (as findings with their codes)."""
    found: list[StoredFinding] = [*stored.findings, *stored.result.findings]
    for cycle in stored.cycles:
        found.extend(cycle.findings)
    found.extend(
        StoredFinding(
            code=hold.code,
            severity="excluded",
            message=hold.reason,
            cycle=hold.index,
            time_s=hold.t_release_s if hold.code in {"starts_loaded", "truncated"} else None,
        )
        for hold in stored.excluded_holds
    )
    estimate = stored.result
    if estimate.k_reason_code and not any(f.code == estimate.k_reason_code for f in found):
        # why k is not determinable, when no finding already says it
        found.append(
            StoredFinding(
                code=estimate.k_reason_code,
                severity="excluded",
                message=estimate.k_reason or "",
                cycle=None,
            )
        )
    unique: list[StoredFinding] = []
    for finding in found:
        if not any(
            f.code == finding.code and f.cycle == finding.cycle and f.message == finding.message
            for f in unique
        ):
            unique.append(finding)
    return unique


def seen_words(finding: StoredFinding) -> str:
    """What a finding saw, in a few words (for a table cell)."""
    wording = WORDS.get(finding.code)
    return wording.seen if wording else finding.message


def shown_findings(stored: StoredAnalysis) -> list[ShownFinding]:
    """Every finding in words, the ones that cost a number first; a result of an estimator
    before codes keeps its sentences, shown as they were written."""
    order = {"excluded": 0, "caution": 1, "note": 2}
    found = all_findings(stored)
    shown = [shown_finding(f, hold_words(stored, f.cycle)) for f in found]
    if not found:
        shown = [
            shown_finding(StoredFinding(code="finding", message=text), "the whole test")
            for text in stored.warnings
        ] + [
            shown_finding(StoredFinding(code="finding", message=text), hold_words(stored, c.index))
            for c in stored.cycles
            for text in c.flags
        ]
    return sorted(shown, key=lambda f: order.get(f.severity or "", 3))
