"""The Jinja2 environment of the pages in ``frontend/templates`` and the one way to render them."""

from __future__ import annotations

from datetime import datetime, timedelta, timezone
from typing import Any, Protocol

from fastapi import Request
from fastapi.responses import HTMLResponse
from fastapi.templating import Jinja2Templates

from app.core.units import SECONDS_PER_DAY
from app.web.csrf import CSRF_FIELD, csrf_token
from app.web.numbers import format_number, format_permeability
from app.web.paths import PLOTLY_URL, TEMPLATE_DIR
from app.web.static import static_url
from estimator import __version__

templates = Jinja2Templates(directory=TEMPLATE_DIR)
environment = templates.env
environment.autoescape = True  # every template, whatever its extension
environment.trim_blocks = True
environment.lstrip_blocks = True


def local_time(moment: datetime | None, offset_min: int | None = None) -> str:
    """A stored UTC moment as the wall-clock time where it happened (UTC when not known)."""
    if moment is None:
        return "—"
    zone = timezone(timedelta(minutes=offset_min or 0))
    return moment.astimezone(zone).strftime("%Y-%m-%d %H:%M")


def local_date(moment: datetime | None, offset_min: int | None = None) -> str:
    return local_time(moment, offset_min)[:10]


environment.filters["number"] = format_number
environment.filters["permeability"] = format_permeability
environment.filters["local_time"] = local_time
environment.filters["local_date"] = local_date


def visit_day(moment: datetime, first_visit_at: datetime) -> int:
    """Whole days from the patient's first visit: when a visit was, in the pseudonymous view."""
    return int((moment - first_visit_at).total_seconds() // SECONDS_PER_DAY)


environment.filters["visit_day"] = visit_day
environment.globals["version"] = __version__
environment.globals["plotly_url"] = PLOTLY_URL
environment.globals["static_url"] = static_url


class Viewer(Protocol):
    """Who a page is shown to, as the page header and the templates ask (the roles they
    check with are the shell's to provide)."""

    @property
    def name(self) -> str: ...
    @property
    def is_clinical(self) -> bool: ...
    def has_role(self, role: Any) -> bool: ...


def render(
    request: Request,
    template: str,
    *,
    user: Viewer | None,
    status_code: int = 200,
    **context: Any,
) -> HTMLResponse:
    """A page, with the signed-in user, the CSRF token and the app version in its context.

    The log-in form passes its own (pre-session) ``csrf_token``."""
    if "csrf_token" not in context:
        context["csrf_token"] = csrf_token(request)
    context.update(
        user=user,
        csrf_field=CSRF_FIELD,
        embedded=request.app.state.settings.is_embedded,
    )
    return templates.TemplateResponse(request, template, context, status_code=status_code)
