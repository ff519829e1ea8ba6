"""Friendly HTML error pages for browser requests (the API keeps its JSON answers)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from html import escape
from urllib.parse import quote

from fastapi import Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.core.config import Settings
from app.core.db import session_factory
from app.identity.cookies import session_cookie
from app.identity.roles import Role
from app.identity.sessions import resolve_session
from app.web.templates import render

API_PREFIX = "/api/"

logger = logging.getLogger("chamberlab.pages")

TITLES = {
    400: "The request could not be used",
    401: "Please log in",
    403: "You do not have access to this page",
    404: "Page not found",
    405: "Not available here",
    409: "This conflicts with existing data",
    413: "The file is too large",
    422: "Some of the values could not be used",
    429: "Too many attempts",
    500: "Something went wrong on our side",
    503: "chamberlab is briefly unavailable",
}


@dataclass(frozen=True)
class SignedInUser:
    """Who is signed in, for the error page's header (detached from any database session)."""

    name: str
    roles: frozenset[Role]
    is_clinical: bool

    def has_role(self, role: Role) -> bool:
        return role in self.roles


def signed_in_user(request: Request) -> SignedInUser | None:
    """The user behind the session cookie, or None: an error page must render regardless."""
    settings: Settings = request.app.state.settings
    token = session_cookie(request, settings)
    if not token:
        return None
    try:
        with session_factory(settings.database_url)() as session:
            user = resolve_session(session=session, token=token, settings=settings).user
            return SignedInUser(user.name, user.roles, user.is_clinical)
    except Exception:  # an expired session, or the database is what failed
        return None


def is_page_request(request: Request) -> bool:
    return not request.url.path.startswith(API_PREFIX)


def login_redirect(request: Request) -> RedirectResponse:
    target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
    return RedirectResponse(f"/login?next={quote(target, safe='')}", status_code=303)


# The code of app.identity.deps.PasswordChangeRequiredError: a temporary password.
PASSWORD_CHANGE_REQUIRED = "password_change_required"
ACCOUNT_PAGE = "/account"


def error_page(request: Request, status_code: int, message: str, code: str = "") -> Response:
    """The error page; a lapsed or missing log-in on a page goes to the log-in form instead,
    and a temporary password to the account page, to be changed."""
    if status_code == 401 and request.method == "GET":
        return login_redirect(request)
    if code == PASSWORD_CHANGE_REQUIRED and request.method == "GET":
        target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
        return RedirectResponse(f"{ACCOUNT_PAGE}?next={quote(target, safe='')}", status_code=303)
    title = TITLES.get(status_code, TITLES[400] if status_code < 500 else TITLES[500])
    try:
        return render(
            request,
            "errors/error.html",
            user=signed_in_user(request),
            status_code=status_code,
            code=status_code,
            title=title,
            message=message,
        )
    except Exception:
        # The error page itself failed: a bare page still beats a traceback or a blank answer.
        logger.exception("the error page could not be rendered")
        return HTMLResponse(
            f"<!doctype html><title>{escape(title)}</title><h1>{escape(title)}</h1>"
            f"<p>{escape(message)}</p>",
            status_code=status_code,
        )
