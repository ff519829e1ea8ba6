"""The identity API: ``/auth`` (log in with a cookie and a bearer token, log out, who am
I) and ``/users`` (the admins' user management)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request, Response

from app.core.deps import SessionDep, SettingsDep
from app.core.schemas import EntityId, Page
from app.identity import service
from app.identity.cookies import clear_session_cookie, set_session_cookie
from app.identity.deps import AdminUser, CurrentUser, current_session
from app.identity.login import log_in, log_out
from app.identity.models import UserSession
from app.identity.schemas import LoginRequest, LoginResponse, UserCreate, UserRead, UserUpdate
from app.web.csrf import csrf_token, rotate_nonce

auth_router = APIRouter(prefix="/auth", tags=["auth"])


@auth_router.post("/login", response_model=LoginResponse, responses={401: {}, 429: {}})
def login(
    data: LoginRequest,
    request: Request,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
) -> LoginResponse:
    issued = log_in(session=session, email=data.email, password=data.password, settings=settings)
    set_session_cookie(response, issued.token, settings)
    rotate_nonce(request)
    return LoginResponse(
        token=issued.token,
        expires_at=issued.session.expires_at,
        csrf_token=csrf_token(request),
        user=UserRead.model_validate(issued.session.user),
    )


@auth_router.post("/logout", status_code=204)
def logout(
    session: SessionDep,
    row: Annotated[UserSession, Depends(current_session)],
) -> Response:
    log_out(session=session, row=row)
    response = Response(status_code=204)
    clear_session_cookie(response)
    return response


@auth_router.get("/me", response_model=UserRead)
def me(user: CurrentUser) -> UserRead:
    return UserRead.model_validate(user)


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
    return UserRead.model_validate(service.create_user(session=session, data=data, actor=admin))


@users_router.get("/{user_id}", response_model=UserRead)
def get_user(user_id: EntityId, session: SessionDep, _admin: AdminUser) -> UserRead:
    return UserRead.model_validate(service.get_user(session=session, user_id=user_id))


@users_router.patch("/{user_id}", response_model=UserRead)
def update_user(
    user_id: EntityId, data: UserUpdate, session: SessionDep, admin: AdminUser
) -> UserRead:
    user = service.update_user(session=session, user_id=user_id, data=data, actor=admin)
    return UserRead.model_validate(user)
