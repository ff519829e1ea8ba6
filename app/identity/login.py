"""Checking credentials: argon2 verification, throttled failures, audited outcomes.

A refusal looks the same whether or not the e-mail belongs to an account: the same status
and message, an argon2 verification of the same cost, and the same throttling.
"""

from __future__ import annotations

import math
from typing import NoReturn

from sqlalchemy.orm import Session

from app.audit.service import record_event
from app.core.config import Settings
from app.core.db import utcnow
from app.core.errors import AuthenticationError, TooManyAttemptsError
from app.core.security import burn_password_check, verify_password
from app.identity.models import User, UserSession
from app.identity.password_policy import EMAIL_SHAPE
from app.identity.service import find_user_by_email
from app.identity.sessions import IssuedToken, open_session, revoke_session
from app.identity.throttle import (
    ThrottleKey,
    ThrottleStore,
    login_keys,
    normalised_email,
    throttle_store,
)

WRONG_CREDENTIALS = "wrong e-mail or password"
# What an audit row keeps of an e-mail that belongs to no account.
TYPED_EMAIL_MAX = 64


class LoginThrottledError(TooManyAttemptsError, status_code=429, code="too_many_attempts"):
    def __init__(self, retry_after_s: int) -> None:
        super().__init__(f"too many failed log-ins; try again in {retry_after_s} s")
        self.retry_after_s = retry_after_s


def typed_email_for_audit(email: str) -> str:
    """The unknown e-mail as the audit log may keep it: normalised, capped, and only when it
    has the shape of an address (no password may have it, see password_policy), so that a
    password typed into the e-mail field is never stored."""
    normalised = normalised_email(email)
    if not EMAIL_SHAPE.match(normalised):
        return "(not an e-mail address)"
    if len(normalised) > TYPED_EMAIL_MAX:
        return normalised[: TYPED_EMAIL_MAX - 1] + "…"
    return normalised


def _refuse(
    session: Session,
    store: ThrottleStore,
    keys: tuple[ThrottleKey, ...],
    *,
    user: User | None,
    detail: str,
) -> NoReturn:
    store.failed(keys)
    record_event(
        session,
        actor=user,
        action="login_failed",
        entity_type="user",
        entity_id=user.id if user else None,
        detail=detail,
    )
    session.commit()
    raise AuthenticationError(WRONG_CREDENTIALS)


def log_in(
    *, session: Session, email: str, password: str, address: str, settings: Settings
) -> IssuedToken:
    """A new session for valid credentials from ``address``; every refusal is audited."""
    store = throttle_store(session, settings)
    keys = login_keys(address=address, email=email, settings=settings)
    wait_s = store.wait_s(keys)
    if wait_s > 0:
        # Not audited: the failures that led here were, and a spray must not fill the log.
        raise LoginThrottledError(max(1, math.ceil(wait_s)))
    user = find_user_by_email(session=session, email=email)
    if user is None:
        burn_password_check(password)
        _refuse(
            session, store, keys, user=None, detail=f"unknown e-mail {typed_email_for_audit(email)}"
        )
    if not verify_password(password, user.password_hash) or not user.is_active:
        detail = "wrong password" if user.is_active else "account deactivated"
        _refuse(session, store, keys, user=user, detail=detail)
    store.forget(keys[-1])
    user.last_login_at = utcnow()
    issued = open_session(session=session, user=user, settings=settings)
    record_event(session, actor=user, action="login", entity_type="user", entity_id=user.id)
    session.commit()
    return issued


def log_out(*, session: Session, row: UserSession) -> None:
    revoke_session(row)
    record_event(
        session, actor=row.user, action="logout", entity_type="user", entity_id=row.user_id
    )
    session.commit()
