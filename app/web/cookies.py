"""The names of chamberlab's cookies: ``__Host-`` outside the embedded mode.

A ``__Host-`` cookie is only accepted by the browser when it is Secure, has Path=/ and no
Domain, so a sibling sub-domain cannot plant ("toss") one. The embedded mode serves plain
http on loopback, where Secure cookies cannot be set, and keeps the bare names.
"""

from __future__ import annotations

from app.core.config import Settings

HOST_PREFIX = "__Host-"
SESSION_COOKIE = "chamberlab_session"
PRE_SESSION_COOKIE = "chamberlab_csrf"


def cookie_name(base: str, settings: Settings) -> str:
    return base if settings.is_embedded else HOST_PREFIX + base


def session_cookie_name(settings: Settings) -> str:
    return cookie_name(SESSION_COOKIE, settings)
