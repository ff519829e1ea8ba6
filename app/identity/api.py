"""The identity API: ``/auth`` (log in with a cookie and a bearer token, log out, who am
I, change one's password) and ``/users`` (the admins' user management, and the clinicians'
confirmation of proposed clinical roles)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request, Response

from app.core.deps import SessionDep, SettingsDep
from app.core.schemas import EntityId, Page
from app.identity import service
from app.identity.cookies import clear_session_cookie, set_session_cookie
from app.identity.deps import AdminUser, ClinicianUser, any_session, source_address
from app.identity.login import log_in, log_out
from app.identity.models import UserSession
from app.identity.schemas import (
    LoginRequest,
    LoginResponse,
    PasswordChange,
    UserCreate,
    UserRead,
    UserUpdate,
)
from app.web.csrf import session_csrf_token

auth_router = APIRouter(prefix="/auth", tags=["auth"])

AnySession = Annotated[UserSession, Depends(any_session)]


@auth_router.post("/login", response_model=LoginResponse, responses={401: {}, 429: {}})
def login(
    data: LoginRequest,
    request: Request,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
) -> LoginResponse:
    issued = log_in(
        session=session,
        email=data.email,
        password=data.password,
        address=source_address(request),
        settings=settings,
    )
    set_session_cookie(response, issued.token, settings)
    return LoginResponse(
        token=issued.token,
        expires_at=issued.session.expires_at,
        csrf_token=session_csrf_token(issued.token, settings),
        user=UserRead.model_validate(issued.session.user),
    )


@auth_router.post("/logout", status_code=204)
def logout(session: SessionDep, settings: SettingsDep, row: AnySession) -> Response:
    log_out(session=session, row=row)
    response = Response(status_code=204)
    clear_session_cookie(response, settings)
    return response


@auth_router.get("/me", response_model=UserRead)
def me(row: AnySession) -> UserRead:
    """Answers also while the password must be changed (see ``password_must_change``)."""
    return UserRead.model_validate(row.user)


@auth_router.post("/password", status_code=204, responses={422: {}})
def change_password(data: PasswordChange, session: SessionDep, row: AnySession) -> Response:
    """Change one's own password; every other session of the account ends."""
    service.change_own_password(
        session=session,
        row=row,
        current_password=data.current_password,
        new_password=data.new_password,
    )
    return Response(status_code=204)


users_router = APIRouter(prefix="/users", tags=["users"])


@users_router.get("", response_model=Page[UserRead])
def list_users(
    session: SessionDep,
    admin: AdminUser,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> Page[UserRead]:
    route = "GET /api/v1/users"
    users, total = service.view_users(
        session=session, actor=admin, route=route, limit=limit, offset=offset
    )
    items = [UserRead.model_validate(user) for user in users]
    return Page[UserRead](items=items, total=total, limit=limit, offset=offset)


@users_router.post("", response_model=UserRead, status_code=201)
def create_user(data: UserCreate, session: SessionDep, admin: AdminUser) -> UserRead:
    """A new account: its password is temporary, its clinical roles only proposed."""
    return UserRead.model_validate(service.create_user(session=session, data=data, actor=admin))


@users_router.get("/role-proposals", response_model=list[UserRead])
def role_proposals(session: SessionDep, _clinician: ClinicianUser) -> list[UserRead]:
    """Accounts whose proposed clinical roles wait for a clinician's confirmation."""
    return [UserRead.model_validate(user) for user in service.pending_proposals(session=session)]


@users_router.post("/{user_id}/role-proposals/confirm", response_model=UserRead)
def confirm_roles(user_id: EntityId, session: SessionDep, clinician: ClinicianUser) -> UserRead:
    user = service.decide_proposal(
        session=session, user_id=user_id, clinician=clinician, confirm=True
    )
    return UserRead.model_validate(user)


@users_router.post("/{user_id}/role-proposals/decline", response_model=UserRead)
def decline_roles(user_id: EntityId, session: SessionDep, clinician: ClinicianUser) -> UserRead:
    user = service.decide_proposal(
        session=session, user_id=user_id, clinician=clinician, confirm=False
    )
    return UserRead.model_validate(user)


@users_router.get("/{user_id}", response_model=UserRead)
def get_user(user_id: EntityId, session: SessionDep, _admin: AdminUser) -> UserRead:
    return UserRead.model_validate(service.get_user(session=session, user_id=user_id))


@users_router.patch("/{user_id}", response_model=UserRead)
def update_user(
    user_id: EntityId, data: UserUpdate, session: SessionDep, admin: AdminUser
) -> UserRead:
    """Roles, name, activity, a password reset (temporary: changed at the next log-in)."""
    user = service.update_user(session=session, user_id=user_id, data=data, actor=admin)
    return UserRead.model_validate(user)
