"""Pages of identity: log-in and log-out (the browser's side of ``/auth``), one's own account
(password change, and for clinicians the clinical roles waiting for confirmation), and the
admins' user list, new-user form and edit page."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any
from urllib.parse import quote

from fastapi import APIRouter, Depends, Form, Query, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import ValidationError

from app.core.deps import SessionDep, SettingsDep
from app.core.errors import (
    AuthenticationError,
    ConflictError,
    TooManyAttemptsError,
    UnprocessableError,
)
from app.core.schemas import EntityId
from app.core.security import MIN_PASSWORD_LENGTH
from app.identity import service
from app.identity.cookies import clear_session_cookie, set_session_cookie
from app.identity.deps import AdminUser, ClinicianUser, any_session, source_address
from app.identity.login import log_in, log_out
from app.identity.models import User, UserSession
from app.identity.password_policy import WeakPasswordError
from app.identity.roles import Role
from app.identity.schemas import MAX_PASSWORD_LENGTH, UserCreate, UserUpdate
from app.web.csrf import login_csrf_token, require_login_csrf
from app.web.forms import ANY_TYPE, FORM_LEVEL, field_errors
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


def login_page(request: Request, **context: Any) -> HTMLResponse:
    # The log-in form's token is bound to the pre-session nonce, even under a stale session.
    return render(
        request, "auth/login.html", user=None, csrf_token=login_csrf_token(request), **context
    )


@router.get("/login", response_class=HTMLResponse)
def login_form(request: Request, next: str | None = None) -> HTMLResponse:
    return login_page(request, next=safe_next(next), email="")


@router.post("/login", dependencies=[Depends(require_login_csrf)])
def login(
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    email: Annotated[str, Form(max_length=254)],
    password: Annotated[str, Form(max_length=1024)],
    next: Annotated[str | None, Form(max_length=2000)] = None,
) -> Response:
    try:
        issued = log_in(
            session=session,
            email=email,
            password=password,
            address=source_address(request),
            settings=settings,
        )
    except (AuthenticationError, TooManyAttemptsError) as refused:
        return login_page(
            request,
            status_code=refused.status_code,
            next=safe_next(next),
            email=email,
            error=refused.message,
        )
    target = safe_next(next)
    if issued.session.user.password_must_change:
        target = f"{ACCOUNT}?next={quote(target, safe='')}"
    response = RedirectResponse(target, status_code=303)
    set_session_cookie(response, issued.token, settings)
    return response


AnySession = Annotated[UserSession, Depends(any_session)]


@router.post("/logout")
def logout(session: SessionDep, settings: SettingsDep, row: AnySession) -> RedirectResponse:
    log_out(session=session, row=row)
    response = RedirectResponse("/login", status_code=303)
    clear_session_cookie(response, settings)
    return response


ACCOUNT = "/account"
ACCOUNT_DONE = {
    "password": "Your password was changed; your other sessions have ended.",
    "confirmed": "The roles were confirmed.",
    "declined": "The proposal was declined.",
}


def account_page(
    request: Request, session: SessionDep, row: UserSession, **context: Any
) -> HTMLResponse:
    user = row.user
    proposals = service.pending_proposals(session=session) if user.has_role(Role.CLINICIAN) else []
    context.setdefault("errors", {})
    return render(
        request,
        "auth/account.html",
        user=user,
        account=user,
        nav="account",
        proposals=proposals,
        min_password=MIN_PASSWORD_LENGTH,
        **context,
    )


@router.get(ACCOUNT, response_class=HTMLResponse)
def account(
    request: Request,
    session: SessionDep,
    row: AnySession,
    next: Annotated[str | None, Query(max_length=2000)] = None,
    done: Annotated[str | None, Query(max_length=20)] = None,
) -> HTMLResponse:
    flashes = [{"kind": "success", "text": ACCOUNT_DONE[done]}] if done in ACCOUNT_DONE else []
    shown_next = safe_next(next) if next else ""
    return account_page(request, session, row, next=shown_next, flashes=flashes)


@router.post(f"{ACCOUNT}/password", response_class=HTMLResponse)
def change_password(
    request: Request,
    session: SessionDep,
    row: AnySession,
    current_password: Annotated[str, Form(max_length=MAX_PASSWORD_LENGTH + 1)] = "",
    new_password: Annotated[str, Form(max_length=MAX_PASSWORD_LENGTH + 1)] = "",
    new_password_repeat: Annotated[str, Form(max_length=MAX_PASSWORD_LENGTH + 1)] = "",
    next: Annotated[str | None, Form(max_length=2000)] = None,
) -> Response:
    errors: dict[str, str] = {}
    if new_password != new_password_repeat:
        errors["new_password_repeat"] = "The two passwords differ."
    if not errors:
        try:
            service.change_own_password(
                session=session,
                row=row,
                current_password=current_password,
                new_password=new_password,
            )
        except service.WrongCurrentPasswordError:
            session.rollback()
            errors["current_password"] = "This is not your current password."
        except WeakPasswordError as weak:
            session.rollback()
            errors["new_password"] = weak.message
        except UnprocessableError as refused:
            session.rollback()
            errors["new_password"] = refused.message[:1].upper() + refused.message[1:] + "."
        else:
            # Back to the page a temporary password had held up, or to this page.
            target = safe_next(next) if next else f"{ACCOUNT}?done=password"
            return RedirectResponse(target, status_code=303)
    shown_next = safe_next(next) if next else ""
    return account_page(request, session, row, status_code=422, errors=errors, next=shown_next)


@router.post(f"{ACCOUNT}/role-proposals/{{user_id}}", response_class=HTMLResponse)
def decide_proposal(
    user_id: EntityId,
    session: SessionDep,
    clinician: ClinicianUser,
    decision: Annotated[str, Form(pattern="^(confirm|decline)$")],
) -> Response:
    confirm = decision == "confirm"
    service.decide_proposal(session=session, user_id=user_id, clinician=clinician, confirm=confirm)
    done = "confirmed" if confirm else "declined"
    return RedirectResponse(f"{ACCOUNT}?done={done}", status_code=303)


PAGE_SIZE = 50
ROLE_CHOICES = (
    (Role.CLINICIAN, "Clinician", "sees and edits patients, uploads recordings"),
    (Role.THERAPIST, "Therapist", "sees patients and their results"),
    (Role.ADMIN, "Administrator", "manages users, exports the cohort, reads the audit log"),
)

# Fixed notices after a successful change: the redirect carries a key, never user text.
DONE = {
    "created": "The user was created. They must change the initial password at their first "
    "log-in; a clinical role is theirs once a clinician confirms it.",
    "saved": "The changes were saved; a new clinical role waits for a clinician's confirmation.",
    "deactivated": "The account was deactivated; its sessions have ended.",
    "reactivated": "The account was reactivated.",
    "password": "The password was reset; every session of this user has ended, and they must "
    "change the new one at their next log-in.",
}

# Messages for people, per field and pydantic error type (pydantic's own name the regex).
FRIENDLY = {
    ("email", "string_pattern_mismatch"): "Enter an e-mail address such as name@clinic.org.",
    ("password", "string_too_short"): f"At least {MIN_PASSWORD_LENGTH} characters.",
    ("password", "string_too_long"): f"At most {MAX_PASSWORD_LENGTH} characters.",
    ("roles", "too_short"): "Choose at least one role.",
    ("roles", ANY_TYPE): "Choose roles from the list.",
}
REQUIRED_TYPES = ("string_too_short", "missing")
USER_FIELDS = ("name", "email", "password", "roles", "is_active")


def field_messages(error: ValidationError) -> dict[str, str]:
    return field_errors(error, USER_FIELDS, friendly=FRIENDLY, required_types=REQUIRED_TYPES)


Text = Annotated[str, Form(max_length=2000)]
Secret = Annotated[str, Form(max_length=MAX_PASSWORD_LENGTH + 1)]
RoleList = Annotated[list[str], Form()]


def chosen_roles(values: list[str]) -> list[str]:
    """The ticked roles; an unknown value is passed on for the schema to refuse."""
    return [value for value in values if value]


def password_mismatch(password: str, repeated: str) -> dict[str, str]:
    return {} if password == repeated else {"password_repeat": "The two passwords differ."}


def user_page(request: Request, user: User, admin: User, **context: Any) -> HTMLResponse:
    return render(
        request,
        "admin/user_edit.html",
        user=admin,
        nav="users",
        subject=user,
        is_self=user.id == admin.id,
        role_choices=ROLE_CHOICES,
        min_password=MIN_PASSWORD_LENGTH,
        **context,
    )


def done_notice(done: str | None) -> list[dict[str, str]]:
    return [{"kind": "success", "text": DONE[done]}] if done in DONE else []


@router.get("/admin/users", response_class=HTMLResponse)
def users_page(
    request: Request,
    session: SessionDep,
    admin: AdminUser,
    page: Annotated[int, Query(ge=1, le=100_000)] = 1,
) -> HTMLResponse:
    offset = (page - 1) * PAGE_SIZE
    users, total = service.view_users(
        session=session, actor=admin, route="GET /admin/users", limit=PAGE_SIZE, offset=offset
    )
    return render(
        request,
        "admin/users.html",
        user=admin,
        nav="users",
        users=users,
        total=total,
        page=page,
        pages=max(1, -(-total // PAGE_SIZE)),
        first=offset + 1,
    )


@router.get("/admin/users/new", response_class=HTMLResponse)
def new_user_form(request: Request, admin: AdminUser) -> HTMLResponse:
    return render(
        request,
        "admin/user_new.html",
        user=admin,
        nav="users",
        values={"name": "", "email": "", "roles": []},
        errors={},
        role_choices=ROLE_CHOICES,
        min_password=MIN_PASSWORD_LENGTH,
    )


@router.post("/admin/users/new", response_class=HTMLResponse)
def create_user(
    request: Request,
    session: SessionDep,
    admin: AdminUser,
    name: Text = "",
    email: Text = "",
    roles: RoleList = [],  # noqa: B006 - FastAPI copies a form default per request
    password: Secret = "",
    password_repeat: Secret = "",
) -> Response:
    values = {"name": name, "email": email, "roles": chosen_roles(roles)}
    errors: dict[str, str] = {}
    try:
        data = UserCreate(**values, password=password)
    except ValidationError as error:
        errors = field_messages(error)
    errors.update(password_mismatch(password, password_repeat))
    if not errors:
        try:
            created = service.create_user(session=session, data=data, actor=admin)
        except ConflictError:
            errors = {"email": "A user with this e-mail address already exists."}
        except WeakPasswordError as weak:
            session.rollback()
            errors = {"password": weak.message}
        else:
            return RedirectResponse(f"/admin/users/{created.id}?done=created", status_code=303)
    return render(
        request,
        "admin/user_new.html",
        user=admin,
        nav="users",
        status_code=422,
        values=values,
        errors=errors,
        role_choices=ROLE_CHOICES,
        min_password=MIN_PASSWORD_LENGTH,
    )


@router.get("/admin/users/{user_id}", response_class=HTMLResponse)
def edit_user_form(
    request: Request,
    user_id: EntityId,
    session: SessionDep,
    admin: AdminUser,
    done: Annotated[str | None, Query(max_length=20)] = None,
) -> HTMLResponse:
    subject = service.get_user(session=session, user_id=user_id)
    values = {"name": subject.name, "roles": sorted(subject.roles)}
    return user_page(request, subject, admin, values=values, errors={}, flashes=done_notice(done))


def apply_update(
    request: Request,
    session: SessionDep,
    admin: User,
    user_id: int,
    fields: dict[str, object],
    *,
    done: str,
    values: Mapping[str, object] | None = None,
    extra_errors: dict[str, str] | None = None,
) -> Response:
    """Validate ``fields`` as a UserUpdate and apply it; the edit page with messages if refused."""
    subject = service.get_user(session=session, user_id=user_id)
    errors = dict(extra_errors or {})
    try:
        data = UserUpdate(**fields)
    except ValidationError as error:
        errors = {**field_messages(error), **errors}
    if not errors:
        try:
            service.update_user(session=session, user_id=user_id, data=data, actor=admin)
        except WeakPasswordError as weak:
            session.rollback()
            errors = {"password": weak.message}
        except UnprocessableError as refused:
            session.rollback()
            errors = {FORM_LEVEL: refused.message[:1].upper() + refused.message[1:] + "."}
        else:
            return RedirectResponse(f"/admin/users/{user_id}?done={done}", status_code=303)
    shown = values or {"name": subject.name, "roles": sorted(subject.roles)}
    return user_page(request, subject, admin, status_code=422, values=shown, errors=errors)


@router.post("/admin/users/{user_id}", response_class=HTMLResponse)
def update_user(
    request: Request,
    user_id: EntityId,
    session: SessionDep,
    admin: AdminUser,
    name: Text = "",
    roles: RoleList = [],  # noqa: B006 - FastAPI copies a form default per request
) -> Response:
    """Name and roles. Unchanged roles are not sent, so admins can rename themselves."""
    subject = service.get_user(session=session, user_id=user_id)
    wanted = chosen_roles(roles)
    fields: dict[str, object] = {"name": name}
    if set(wanted) != {role.value for role in subject.roles}:
        fields["roles"] = wanted
    values = {"name": name, "roles": wanted}
    return apply_update(request, session, admin, user_id, fields, done="saved", values=values)


@router.post("/admin/users/{user_id}/active", response_class=HTMLResponse)
def set_active(
    request: Request,
    user_id: EntityId,
    session: SessionDep,
    admin: AdminUser,
    active: Annotated[bool, Form()],
) -> Response:
    done = "reactivated" if active else "deactivated"
    return apply_update(request, session, admin, user_id, {"is_active": active}, done=done)


@router.post("/admin/users/{user_id}/password", response_class=HTMLResponse)
def reset_password(
    request: Request,
    user_id: EntityId,
    session: SessionDep,
    admin: AdminUser,
    password: Secret = "",
    password_repeat: Secret = "",
) -> Response:
    return apply_update(
        request,
        session,
        admin,
        user_id,
        {"password": password},
        done="password",
        extra_errors=password_mismatch(password, password_repeat),
    )
