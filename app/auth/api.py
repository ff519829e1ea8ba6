"""``/auth``: log in (cookie and bearer token), log out, who am I."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response

from app.auth import service
from app.auth.cookies import clear_session_cookie, set_session_cookie
from app.auth.deps import CurrentUser, current_session
from app.auth.models import UserSession
from app.auth.schemas import LoginRequest, LoginResponse
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.users.schemas import UserRead
from app.web.csrf import csrf_token, rotate_nonce

router = APIRouter(prefix="/auth", tags=["auth"])


@router.post("/login", response_model=LoginResponse, responses={401: {}, 429: {}})
def login(
    data: LoginRequest,
    request: Request,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
) -> LoginResponse:
    issued = service.login(
        session=session, email=data.email, password=data.password, settings=settings
    )
    set_session_cookie(response, issued.token, settings)
    rotate_nonce(request)
    return LoginResponse(
        token=issued.token,
        expires_at=issued.session.expires_at,
        csrf_token=csrf_token(request),
        user=UserRead.model_validate(issued.session.user),
    )


@router.post("/logout", status_code=204)
def logout(
    session: SessionDep,
    row: Annotated[UserSession, Depends(current_session)],
) -> Response:
    service.logout(session=session, row=row)
    response = Response(status_code=204)
    clear_session_cookie(response)
    return response


@router.get("/me", response_model=UserRead)
def me(user: CurrentUser) -> UserRead:
    return UserRead.model_validate(user)
