"""The browser's session cookie: HttpOnly, SameSite=Lax, and outside the embedded mode
Secure with the ``__Host-`` prefix (see app/web/cookies.py)."""

from __future__ import annotations

from fastapi import Request, Response

from app.core.config import Settings
from app.web.cookies import SESSION_COOKIE, session_cookie_name

__all__ = ["SESSION_COOKIE", "clear_session_cookie", "session_cookie", "set_session_cookie"]


def set_session_cookie(response: Response, token: str, settings: Settings) -> None:
    response.set_cookie(
        session_cookie_name(settings),
        token,
        max_age=settings.session_absolute_hours * 3600,
        httponly=True,
        samesite="lax",
        secure=not settings.is_embedded,
        path="/",
    )


def clear_session_cookie(response: Response, settings: Settings) -> None:
    response.delete_cookie(
        session_cookie_name(settings),
        path="/",
        secure=not settings.is_embedded,
        httponly=True,
        samesite="lax",
    )


def session_cookie(request: Request, settings: Settings) -> str | None:
    """The session token the browser sent, if any."""
    return request.cookies.get(session_cookie_name(settings))
