"""Log-in and log-out pages (the browser's side of ``/auth``)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Form, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.auth import service
from app.auth.cookies import clear_session_cookie, set_session_cookie
from app.auth.deps import current_session
from app.auth.models import UserSession
from app.core.db import SessionDep
from app.core.deps import SettingsDep
from app.core.errors import AuthenticationError, TooManyAttemptsError
from app.web.csrf import require_csrf, rotate_nonce
from app.web.templates import render

router = APIRouter(include_in_schema=False)

HOME = "/patients"


def safe_next(target: str | None) -> str:
    """Only a path on this site: an open redirect would lend our name to phishing."""
    if not target or not target.startswith("/") or target.startswith("//") or "\\" in target:
        return HOME
    return target


@router.get("/", response_class=RedirectResponse)
def home() -> RedirectResponse:
    return RedirectResponse(HOME, status_code=303)


@router.get("/login", response_class=HTMLResponse)
def login_form(request: Request, next: str | None = None) -> HTMLResponse:
    return render(request, "auth/login.html", user=None, next=safe_next(next), email="")


@router.post("/login", dependencies=[Depends(require_csrf)])
def login(
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    email: Annotated[str, Form(max_length=254)],
    password: Annotated[str, Form(max_length=1024)],
    next: Annotated[str | None, Form(max_length=2000)] = None,
) -> Response:
    try:
        issued = service.login(session=session, email=email, password=password, settings=settings)
    except (AuthenticationError, TooManyAttemptsError) as refused:
        return render(
            request,
            "auth/login.html",
            user=None,
            status_code=refused.status_code,
            next=safe_next(next),
            email=email,
            error=refused.message,
        )
    response = RedirectResponse(safe_next(next), status_code=303)
    set_session_cookie(response, issued.token, settings)
    rotate_nonce(request)  # a CSRF nonce planted before the log-in does not outlive it
    return response


@router.post("/logout")
def logout(
    session: SessionDep, row: Annotated[UserSession, Depends(current_session)]
) -> RedirectResponse:
    service.logout(session=session, row=row)
    response = RedirectResponse("/login", status_code=303)
    clear_session_cookie(response)
    return response
