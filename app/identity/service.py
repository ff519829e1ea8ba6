"""Creating, reading and changing users; every change is audited."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.audit.service import record_read
from app.audit.trail import Trail
from app.core.db import count_rows, get_or_404
from app.core.errors import ConflictError, UnprocessableError
from app.core.security import hash_password
from app.identity.models import User
from app.identity.schemas import UserCreate, UserUpdate
from app.identity.sessions import revoke_all_sessions

PASSWORD_KEPT, PASSWORD_CHANGED = "(unchanged)", "(changed)"


def user_snapshot(user: User) -> dict[str, Any]:
    """The audited fields of a user (never the password hash)."""
    return {
        "email": user.email,
        "name": user.name,
        "roles": sorted(user.roles),
        "is_active": user.is_active,
    }


TRAIL = Trail("user", snapshot=user_snapshot, patient_of=lambda _user: None)


def find_user_by_email(*, session: Session, email: str) -> User | None:
    return session.scalars(select(User).where(User.email == email.strip().lower())).one_or_none()


def create_user(*, session: Session, data: UserCreate, actor: User | None) -> User:
    if find_user_by_email(session=session, email=data.email) is not None:
        raise ConflictError(f"a user with e-mail {data.email} already exists")
    user = User(
        email=data.email,
        name=data.name,
        password_hash=hash_password(data.password),
        is_active=True,
        failed_login_count=0,
    )
    user.roles = data.roles
    return TRAIL.insert(session, actor, user)


def get_user(*, session: Session, user_id: int) -> User:
    return get_or_404(session, User, user_id, "user")


def list_users(*, session: Session, limit: int, offset: int) -> tuple[list[User], int]:
    users = session.scalars(select(User).order_by(User.email).limit(limit).offset(offset))
    return list(users), count_rows(session, select(User))


def view_users(
    *, session: Session, actor: User, route: str, limit: int, offset: int
) -> tuple[list[User], int]:
    """``list_users`` for a reader, whose read of the user list is audited (one row)."""
    users, total = list_users(session=session, limit=limit, offset=offset)
    record_read(session, actor=actor, entity_type="user", route=route)
    session.commit()
    return users, total


def update_user(*, session: Session, user_id: int, data: UserUpdate, actor: User) -> User:
    user = get_user(session=session, user_id=user_id)
    before = {**user_snapshot(user), "password": PASSWORD_KEPT}
    if user.id == actor.id and (data.is_active is False or data.roles is not None):
        raise UnprocessableError("you cannot deactivate yourself or change your own roles")
    if data.name is not None:
        user.name = data.name
    if data.roles is not None:
        user.roles = data.roles
    if data.is_active is not None:
        user.is_active = data.is_active
    if data.password is not None:
        user.password_hash = hash_password(data.password)
    if data.password is not None or data.is_active is False:
        revoke_all_sessions(session=session, user_id=user.id)
    password = PASSWORD_KEPT if data.password is None else PASSWORD_CHANGED
    TRAIL.changed(session, actor, user, before, after={**user_snapshot(user), "password": password})
    session.commit()
    return user
