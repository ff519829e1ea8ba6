"""CSRF protection for every state-changing browser request, bound to the session.

A signed-in page carries HMAC(secret, session token) in a hidden form field or a ``<meta>``
tag that scripts echo in ``X-CSRF-Token``. The token is derived from the session cookie
itself, which is HttpOnly: a cross-site page can neither read it nor compute the token, and
a planted cookie cannot lend a token to somebody else's session.

Before a session exists (the log-in form) the token is bound to a random pre-session nonce
in a cookie of its own. Its tokens are derived under another label and accepted by the
log-in form alone (``require_login_csrf``), so a planted nonce never reaches a session.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from http.cookies import SimpleCookie

from fastapi import Request

from app.core.config import Settings
from app.core.errors import PermissionDeniedError
from app.web.cookies import PRE_SESSION_COOKIE, cookie_name, session_cookie_name

CSRF_FIELD = "csrf_token"
CSRF_HEADER = "X-CSRF-Token"
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
EXPIRED = "the form has expired or did not come from chamberlab; reload the page"


class CsrfError(PermissionDeniedError, status_code=403, code="csrf_failed"):
    """The form did not come from one of our pages (or it is from before the last log-in)."""


def _hmac(label: str, value: str, settings: Settings) -> str:
    key = settings.secret_key.get_secret_value().encode()
    return hmac.new(key, f"csrf:{label}:{value}".encode(), hashlib.sha256).hexdigest()


def session_csrf_token(session_token: str, settings: Settings) -> str:
    """The CSRF token of the session whose (secret) token is ``session_token``."""
    return _hmac("session", session_token, settings)


def _settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def pre_session_nonce(request: Request) -> str:
    """The browser's pre-session nonce, or a fresh one the response will set."""
    name = cookie_name(PRE_SESSION_COOKIE, _settings(request))
    nonce = getattr(request.state, "csrf_nonce", None) or request.cookies.get(name)
    if not nonce:
        nonce = secrets.token_urlsafe(32)
        request.state.csrf_nonce = nonce
    return nonce


def login_csrf_token(request: Request) -> str:
    """The token of the log-in form, bound to the pre-session nonce."""
    return _hmac("pre-session", pre_session_nonce(request), _settings(request))


def csrf_token(request: Request) -> str:
    """The token for a page's forms: the session's, or the log-in form's when signed out."""
    settings = _settings(request)
    session_token = request.cookies.get(session_cookie_name(settings))
    if session_token:
        return session_csrf_token(session_token, settings)
    return login_csrf_token(request)


def nonce_cookie(request: Request) -> str | None:
    """The ``Set-Cookie`` value for the pre-session nonce when this request created it."""
    nonce = getattr(request.state, "csrf_nonce", None)
    settings = _settings(request)
    name = cookie_name(PRE_SESSION_COOKIE, settings)
    if not nonce or nonce == request.cookies.get(name):
        return None
    cookie = SimpleCookie()
    cookie[name] = nonce
    morsel = cookie[name]
    morsel["path"] = "/"
    morsel["httponly"] = True
    morsel["samesite"] = "strict"
    morsel["secure"] = not settings.is_embedded
    return morsel.OutputString()


def _matches(expected: str, submitted: str | None) -> None:
    if not submitted or not hmac.compare_digest(expected, submitted):
        raise CsrfError(EXPIRED)


def check_session_token(request: Request, session_token: str, submitted: str | None) -> None:
    """Refuse a cookie-authenticated request whose token is not its session's."""
    _matches(session_csrf_token(session_token, _settings(request)), submitted)


async def submitted_token(request: Request) -> str | None:
    """The CSRF token a state-changing request carries, in its header or its form."""
    if request.method in SAFE_METHODS:
        return None
    submitted = request.headers.get(CSRF_HEADER)
    if submitted is None:
        content_type = request.headers.get("content-type", "")
        if content_type.startswith(("application/x-www-form-urlencoded", "multipart/form-data")):
            form = await request.form()  # cached by Starlette for the route's own Form fields
            value = form.get(CSRF_FIELD)
            submitted = value if isinstance(value, str) else None
    return submitted


async def require_login_csrf(request: Request) -> None:
    """Dependency of the log-in form, posted before a session exists."""
    if request.method in SAFE_METHODS:
        return
    name = cookie_name(PRE_SESSION_COOKIE, _settings(request))
    nonce = request.cookies.get(name)
    if not nonce:
        raise CsrfError(EXPIRED)
    _matches(_hmac("pre-session", nonce, _settings(request)), await submitted_token(request))
