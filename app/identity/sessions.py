"""Opening, resolving and revoking log-in sessions."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import select, update
from sqlalchemy.orm import Session, joinedload

from app.core.config import Settings
from app.core.db import utcnow
from app.core.errors import AuthenticationError
from app.core.security import new_token, token_digest
from app.identity.models import User, UserSession

# Refreshing last_seen_at on every request would turn each read into a write.
LAST_SEEN_RESOLUTION = timedelta(seconds=60)


@dataclass(frozen=True)
class IssuedToken:
    token: str
    session: UserSession


def open_session(*, session: Session, user: User, settings: Settings) -> IssuedToken:
    """A fresh random token for ``user``; only its digest is stored."""
    now = utcnow()
    token = new_token()
    row = UserSession(
        user=user,
        token_hash=token_digest(token, settings.secret_key.get_secret_value()),
        created_at=now,
        last_seen_at=now,
        expires_at=now + timedelta(hours=settings.session_absolute_hours),
    )
    session.add(row)
    return IssuedToken(token=token, session=row)


def idle_expiry(row: UserSession, settings: Settings) -> datetime:
    return row.last_seen_at + timedelta(minutes=settings.session_idle_minutes)


def resolve_session(*, session: Session, token: str, settings: Settings) -> UserSession:
    """The live session behind ``token``, or AuthenticationError when it is unknown or over."""
    digest = token_digest(token, settings.secret_key.get_secret_value())
    # The user and its roles in the same query: every request asks for them. Its proposed
    # roles only when asked for (a few account pages): loaded with it, they cost every
    # request a query of their own.
    user = joinedload(UserSession.user)
    row = (
        session.scalars(
            select(UserSession)
            .where(UserSession.token_hash == digest)
            .options(user.joinedload(User.role_rows), user.lazyload(User.proposal_rows))
        )
        .unique()
        .one_or_none()
    )
    now = utcnow()
    if row is None or row.revoked_at is not None:
        raise AuthenticationError("not logged in or the session was ended")
    if now >= row.expires_at or now >= idle_expiry(row, settings):
        raise AuthenticationError("the session has expired; log in again")
    if not row.user.is_active:
        raise AuthenticationError("the account is deactivated")
    if now - row.last_seen_at >= LAST_SEEN_RESOLUTION:
        row.last_seen_at = now
        session.commit()
    return row


def revoke_session(row: UserSession) -> None:
    row.revoked_at = utcnow()


def revoke_all_sessions(*, session: Session, user_id: int) -> None:
    session.execute(
        update(UserSession)
        .where(UserSession.user_id == user_id, UserSession.revoked_at.is_(None))
        .values(revoked_at=utcnow())
    )


def revoke_other_sessions(*, session: Session, user_id: int, keep_id: int) -> None:
    session.execute(
        update(UserSession)
        .where(
            UserSession.user_id == user_id,
            UserSession.id != keep_id,
            UserSession.revoked_at.is_(None),
        )
        .values(revoked_at=utcnow())
    )
