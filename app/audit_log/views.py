"""The audit-log page for admins: filtered and paginated, newest first."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import date, datetime, time, timedelta, timezone
from typing import Annotated, Any
from urllib.parse import urlencode

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse
from sqlalchemy.orm import Session

from app.audit.models import ACTIONS
from app.audit.schemas import AuditEventRead
from app.audit.service import AuditedQuery, audit_query, list_events, record_read
from app.audit_log.redaction import audit_event_out
from app.core.deps import SessionDep
from app.core.units import MAX_UTC_OFFSET_MIN
from app.identity import service as users
from app.identity.deps import AdminUser
from app.identity.models import User
from app.patients.service import patient_id_for, study_codes
from app.web.templates import render

router = APIRouter(include_in_schema=False)

PAGE_SIZE = 50
MAX_USERS_LISTED = 1000
MAX_VALUE_CHARS = 160
FilterText = Annotated[str, Query(max_length=64)]
# The form's fields an admin reads as typed in the audit log, where the page understood
# them (a user and an action from the lists, the days); the patient field (free text,
# where a name may be typed) is stored only redacted, as is any field the page refused.
READABLE_FIELDS = frozenset({"user", "action", "since", "until", "page"})


@dataclass(frozen=True)
class Filters:
    """What the form asked for, as typed (to fill the form again) and as understood."""

    values: dict[str, str]
    errors: dict[str, str]
    query: dict[str, Any]
    offset_min: int


@dataclass(frozen=True)
class Row:
    event: AuditEventRead
    actor: User | None
    study_code: str | None
    changes: list[tuple[str, str, str]]


def shown_value(value: Any) -> str:
    """An audited value in a table cell: lists joined, long text cut short."""
    if value is None:
        return "—"
    if isinstance(value, list):
        value = ", ".join(str(v) for v in value)
    text = str(value)
    return text if len(text) <= MAX_VALUE_CHARS else text[: MAX_VALUE_CHARS - 1] + "…"


def changes_of(event: AuditEventRead) -> list[tuple[str, str, str]]:
    """(field, old, new) per audited field, already redacted for the reader."""
    old, new = event.old or {}, event.new or {}
    keys = list(dict.fromkeys([*old, *new]))
    return [(key, shown_value(old.get(key)), shown_value(new.get(key))) for key in keys]


def parse_offset(value: str) -> int:
    """The browser's UTC offset (minutes), or 0 (UTC) when it sent none or nonsense."""
    try:
        minutes = int(value)
    except ValueError:
        return 0
    return minutes if abs(minutes) <= MAX_UTC_OFFSET_MIN else 0


def day_start(value: str, zone: timezone, errors: dict[str, str], name: str) -> datetime | None:
    if not value.strip():
        return None
    try:
        return datetime.combine(date.fromisoformat(value.strip()), time.min, tzinfo=zone)
    except ValueError:
        errors[name] = "Enter a date as YYYY-MM-DD."
        return None


def parse_filters(session: Session, values: dict[str, str]) -> Filters:
    errors: dict[str, str] = {}
    query: dict[str, Any] = {}
    offset_min = parse_offset(values["tz"])
    zone = timezone(timedelta(minutes=offset_min))
    if values["user"]:
        if values["user"].isdigit():
            query["actor_id"] = int(values["user"])
        else:
            errors["user"] = "Choose a user from the list."
    if values["patient"].strip():
        patient_id = patient_id_for(session=session, term=values["patient"])
        if patient_id is None:
            errors["patient"] = "No patient has this study code."
        query["patient_id"] = patient_id
    if values["action"]:
        if values["action"] in ACTIONS:
            query["action"] = values["action"]
        else:
            errors["action"] = "Choose an action from the list."
    since = day_start(values["since"], zone, errors, "since")
    last = day_start(values["until"], zone, errors, "until")
    if since and last and last < since:
        errors["until"] = "The last day is before the first day."
    query["since"] = since
    query["until"] = last + timedelta(days=1) if last else None
    return Filters(values=values, errors=errors, query=query, offset_min=offset_min)


def zone_label(offset_min: int) -> str:
    """``UTC`` or ``UTC+01:00``: the zone the page's times are written in."""
    if offset_min == 0:
        return "UTC"
    sign = "+" if offset_min > 0 else "−"
    hours, minutes = divmod(abs(offset_min), 60)
    return f"UTC{sign}{hours:02d}:{minutes:02d}"


@router.get("/admin/audit", response_class=HTMLResponse)
def audit_page(
    request: Request,
    session: SessionDep,
    admin: AdminUser,
    user: FilterText = "",
    patient: FilterText = "",
    action: FilterText = "",
    since: FilterText = "",
    until: FilterText = "",
    tz: FilterText = "",
    page: Annotated[int, Query(ge=1, le=100_000)] = 1,
) -> HTMLResponse:
    values = {
        "user": user,
        "patient": patient,
        "action": action,
        "since": since,
        "until": until,
        "tz": tz,
    }
    filters = parse_filters(session, values)
    people, _total_users = users.list_users(session=session, limit=MAX_USERS_LISTED, offset=0)
    by_id = {person.id: person for person in people}
    rows: list[Row] = []
    total = 0
    if not filters.errors:
        query = audit_query(**filters.query)
        offset = (page - 1) * PAGE_SIZE
        events, total = list_events(session=session, query=query, limit=PAGE_SIZE, offset=offset)
        patient_ids = [event.patient_id for event in events if event.patient_id]
        codes = study_codes(session=session, patient_ids=patient_ids)
        for event in events:
            shown = audit_event_out(event, reader_is_clinical=admin.is_clinical)
            actor = by_id.get(event.actor_id or 0)
            rows.append(Row(shown, actor, codes.get(event.patient_id or 0), changes_of(shown)))
    kept = {key: value for key, value in values.items() if value}
    used = [key for key in kept if key not in ("tz", "page")]
    # The browser's zone (tz) only changes how times are written: not a filter, not kept.
    asked = AuditedQuery(
        {**{key: kept[key] for key in used}, "page": page}, READABLE_FIELDS - set(filters.errors)
    )
    record_read(
        session,
        actor=admin,
        entity_type="audit_log",
        route="GET /admin/audit",
        query=asked,
    )
    session.commit()
    return render(
        request,
        "admin/audit.html",
        user=admin,
        nav="audit",
        status_code=422 if filters.errors else 200,
        values=values,
        errors=filters.errors,
        rows=rows,
        total=total,
        page=page,
        pages=max(1, -(-total // PAGE_SIZE)),
        first=(page - 1) * PAGE_SIZE + 1,
        offset_min=filters.offset_min,
        zone_label=zone_label(filters.offset_min),
        user_options=[("", "Anyone")] + [(str(p.id), f"{p.name} ({p.email})") for p in people],
        action_options=[("", "Any action")] + [(a, a.replace("_", " ")) for a in ACTIONS],
        page_link=lambda number: "?" + urlencode({**kept, "page": number}),
    )
