"""``/auth``: log in (cookie and bearer token), log out, who am I."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Response

from app.auth import service
from app.auth.deps import SESSION_COOKIE, CurrentUser, current_session
from app.auth.models import UserSession
from app.auth.schemas import LoginRequest, LoginResponse
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.users.schemas import UserRead

router = APIRouter(prefix="/auth", tags=["auth"])


@router.post("/login", response_model=LoginResponse, responses={401: {}, 429: {}})
def login(
    data: LoginRequest, response: Response, session: SessionDep, settings: SettingsDep
) -> LoginResponse:
    issued = service.login(
        session=session, email=data.email, password=data.password, settings=settings
    )
    response.set_cookie(
        SESSION_COOKIE,
        issued.token,
        max_age=settings.session_absolute_hours * 3600,
        httponly=True,
        samesite="lax",
        secure=not settings.is_embedded,
        path="/",
    )
    return LoginResponse(
        token=issued.token,
        expires_at=issued.session.expires_at,
        user=UserRead.model_validate(issued.session.user),
    )


@router.post("/logout", status_code=204)
def logout(
    session: SessionDep,
    row: Annotated[UserSession, Depends(current_session)],
) -> Response:
    service.logout(session=session, row=row)
    response = Response(status_code=204)
    response.delete_cookie(SESSION_COOKIE, path="/")
    return response


@router.get("/me", response_model=UserRead)
def me(user: CurrentUser) -> UserRead:
    return UserRead.model_validate(user)
