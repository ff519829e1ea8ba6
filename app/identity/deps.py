"""Who is calling, and may they: every route declares one of these dependencies."""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from app.core.db import ModelT, get_or_404
from app.core.deps import SessionDep, SettingsDep
from app.core.errors import AuthenticationError, PermissionDeniedError
from app.identity.cookies import SESSION_COOKIE, session_cookie
from app.identity.models import User, UserSession
from app.identity.roles import Role
from app.identity.sessions import resolve_session
from app.web.csrf import check_session_token, submitted_token

__all__ = ["SESSION_COOKIE"]

_bearer = HTTPBearer(auto_error=False, description="The token returned by POST /auth/login")


class PasswordChangeRequiredError(
    PermissionDeniedError, status_code=403, code="password_change_required"
):
    """The password was set by an admin: nothing but changing it is allowed until then."""


# What a plain HTML form (or a CORS "simple request") can send from another site; anything
# else (PATCH, DELETE, a JSON body) needs a CORS preflight, which this service never grants.
FORGEABLE_MEDIA_TYPES = frozenset(
    {"", "application/x-www-form-urlencoded", "multipart/form-data", "text/plain"}
)


def cross_site_forgeable(request: Request) -> bool:
    media_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    return request.method == "POST" and media_type in FORGEABLE_MEDIA_TYPES


def source_address(request: Request) -> str:
    """The caller's address (the proxy's client, where uvicorn trusts its forwarded headers)."""
    return request.client.host if request.client else "unknown"


def any_session(
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    csrf: Annotated[str | None, Depends(submitted_token)],
) -> UserSession:
    """The caller's live session, from ``Authorization: Bearer`` or the session cookie, even
    one whose password must be changed first (the password change and log-out use this).

    A cookie is sent by the browser on its own, so a request that relies on it and
    that another site could forge (see ``cross_site_forgeable``) must carry the
    CSRF token of that very session. A bearer token is never sent on its own and needs none.
    """
    token = bearer.credentials if bearer is not None else session_cookie(request, settings)
    if not token:
        raise AuthenticationError("not logged in")
    if bearer is None and cross_site_forgeable(request):
        check_session_token(request, token, csrf)
    return resolve_session(session=session, token=token, settings=settings)


async def current_session(row: Annotated[UserSession, Depends(any_session)]) -> UserSession:
    """The caller's live session, refused while its password must be changed."""
    if row.user.password_must_change:
        raise PasswordChangeRequiredError(
            "your password was set by an administrator: change it before going on"
        )
    return row


async def current_user(
    request: Request, row: Annotated[UserSession, Depends(current_session)]
) -> User:
    # Loaded with the session row (see resolve_session): no I/O here.
    request.state.user_id = row.user.id  # whom a refusal further on is audited for
    return row.user


CurrentUser = Annotated[User, Depends(current_user)]


def ensure_role_holder(user: User) -> None:
    """Refuse accounts without any role: they may see no patient data."""
    if not user.roles:
        raise PermissionDeniedError("this account holds no role")


def get_readable(
    session: Session, model: type[ModelT], entity_id: int, label: str, user: User
) -> ModelT:
    """A patient-data row for a user who may see patient records at all (404 if absent)."""
    ensure_role_holder(user)
    return get_or_404(session, model, entity_id, label)


def require_roles(*roles: Role) -> Callable[[User], Awaitable[User]]:
    """A dependency admitting users that hold at least one of ``roles`` (403 otherwise).

    Checks that do no I/O are ``async``: FastAPI runs a plain function in its thread pool.
    """
    allowed = frozenset(roles)
    names = " or ".join(sorted(allowed))

    async def check(user: CurrentUser) -> User:
        if not user.roles & allowed:
            raise PermissionDeniedError(f"this needs the {names} role")
        return user

    check.__name__ = f"require_{'_or_'.join(sorted(allowed))}"
    return check


ClinicianUser = Annotated[User, Depends(require_roles(Role.CLINICIAN))]
ClinicalUser = Annotated[User, Depends(require_roles(Role.CLINICIAN, Role.THERAPIST))]
AdminUser = Annotated[User, Depends(require_roles(Role.ADMIN))]
StaffUser = Annotated[User, Depends(require_roles(Role.CLINICIAN, Role.THERAPIST, Role.ADMIN))]
