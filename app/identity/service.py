"""Creating, reading and changing users; every change is audited.

Two rules keep the pseudonymity meant for admins:

- a password an admin sets (at creation or a reset) is temporary: the user must change it at
  the next log-in (``password_must_change``), so the admin's knowledge of it lapses;
- a clinical role (clinician, therapist) an admin gives is only proposed, and held once a
  clinician other than the proposer and the account confirms it;
- a reset of someone else's password turns their clinical roles back into such proposals, or
  the admin could sign in with the password set and read names as a clinician.

The bootstrap exception: ``chamberlab create-user`` (no acting user) grants clinical roles at
once while the database has no active clinician yet, so that the first clinician exists.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.audit.service import changes, record_event, record_read
from app.audit.trail import Trail
from app.core.db import count_rows, get_or_404
from app.core.errors import ConflictError, PermissionDeniedError, UnprocessableError
from app.core.security import hash_password, verify_password
from app.identity.models import RoleProposal, User, UserRole, UserSession
from app.identity.password_policy import check_password
from app.identity.roles import CLINICAL_ROLES, Role
from app.identity.schemas import UserCreate, UserUpdate
from app.identity.sessions import revoke_all_sessions, revoke_other_sessions

PASSWORD_KEPT, PASSWORD_CHANGED = "(unchanged)", "(changed)"
# The audit rows' details of a user's own changes and of a clinician's decision.
TEMPORARY_REPLACED = "own password set, replacing the temporary one"
OWN_PASSWORD_CHANGED = "own password changed"
ROLES_CONFIRMED = "proposed clinical roles confirmed"
ROLES_DECLINED = "proposed clinical roles declined"


class WrongCurrentPasswordError(UnprocessableError, status_code=422, code="wrong_password"):
    """The current password given with a password change is not the account's."""


def user_snapshot(user: User) -> dict[str, Any]:
    """The audited fields of a user (never the password hash)."""
    return {
        "email": user.email,
        "name": user.name,
        "roles": sorted(user.roles),
        "proposed_roles": sorted(user.proposed_roles),
        "is_active": user.is_active,
        "password_must_change": user.password_must_change,
    }


TRAIL = Trail("user", snapshot=user_snapshot, patient_of=lambda _user: None)


def find_user_by_email(*, session: Session, email: str) -> User | None:
    return session.scalars(select(User).where(User.email == email.strip().lower())).one_or_none()


def has_active_clinician(session: Session) -> bool:
    query = (
        select(User.id)
        .join(UserRole, UserRole.user_id == User.id)
        .where(UserRole.role == Role.CLINICIAN.value, User.is_active.is_(True))
        .limit(1)
    )
    return session.scalars(query).first() is not None


def _propose(user: User, wanted: set[Role], proposer: User | None) -> None:
    """Hold ``wanted``'s other roles at once and propose its clinical roles not yet held;
    a clinical role no longer wanted goes at once (taking a role away needs no second)."""
    held = user.roles
    user.roles = (held & wanted) | (wanted - CLINICAL_ROLES)
    proposed = sorted((wanted & CLINICAL_ROLES) - held)
    kept = [row for row in user.proposal_rows if Role(row.role) in proposed]
    new = {Role(row.role) for row in kept}
    user.proposal_rows = kept + [
        RoleProposal(role=role.value, proposed_by_id=proposer.id if proposer else None)
        for role in proposed
        if role not in new
    ]


def _suspend_clinical_roles(user: User, resetter: User) -> None:
    """Turn the clinical roles held into proposals again after another's password reset.

    Whoever set the password could sign in with it, replace it as the forced change asks,
    and read names as the clinician; so the roles wait, as any admin's proposal does, for a
    clinician other than the resetter and the account. (Should no such clinician remain,
    ``chamberlab create-user`` grants a new one at once, see the bootstrap exception.)
    """
    wanted = user.roles | user.proposed_roles
    user.roles = user.roles - CLINICAL_ROLES
    _propose(user, set(wanted), resetter)


def create_user(*, session: Session, data: UserCreate, actor: User | None) -> User:
    """A new account. Created by an admin (``actor``), its password is temporary and its
    clinical roles are proposals; from the command line (no actor) neither, see above."""
    if find_user_by_email(session=session, email=data.email) is not None:
        raise ConflictError(f"a user with e-mail {data.email} already exists")
    check_password(data.password, email=data.email, name=data.name)
    user = User(
        email=data.email,
        name=data.name,
        password_hash=hash_password(data.password),
        is_active=True,
        password_must_change=actor is not None,
    )
    if actor is None and not has_active_clinician(session):
        user.roles = data.roles
    else:
        _propose(user, set(data.roles), actor)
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
    if data.password is not None:
        check_password(data.password, email=user.email, name=data.name or user.name)
    if data.name is not None:
        user.name = data.name
    if data.roles is not None:
        _propose(user, set(data.roles), actor)
    if data.is_active is not None:
        user.is_active = data.is_active
    if data.password is not None:
        user.password_hash = hash_password(data.password)
        # An admin's password is a temporary one, even for the admin's own account.
        user.password_must_change = True
        if user.id != actor.id:
            _suspend_clinical_roles(user, actor)
    if data.password is not None or data.is_active is False:
        revoke_all_sessions(session=session, user_id=user.id)
    password = PASSWORD_KEPT if data.password is None else PASSWORD_CHANGED
    TRAIL.changed(session, actor, user, before, after={**user_snapshot(user), "password": password})
    session.commit()
    return user


def change_own_password(
    *, session: Session, row: UserSession, current_password: str, new_password: str
) -> None:
    """The signed-in user's new password; every other session of theirs ends."""
    user = row.user
    if not verify_password(current_password, user.password_hash):
        raise WrongCurrentPasswordError("the current password is not right")
    if current_password == new_password:
        raise UnprocessableError("the new password must differ from the current one")
    check_password(new_password, email=user.email, name=user.name)
    before = {**user_snapshot(user), "password": PASSWORD_KEPT}
    was_temporary = user.password_must_change
    user.password_hash = hash_password(new_password)
    user.password_must_change = False
    revoke_other_sessions(session=session, user_id=user.id, keep_id=row.id)
    old, new = changes(before, {**user_snapshot(user), "password": PASSWORD_CHANGED})
    record_event(
        session,
        actor=user,
        action="update",
        entity_type="user",
        entity_id=user.id,
        old=old,
        new=new,
        detail=TEMPORARY_REPLACED if was_temporary else OWN_PASSWORD_CHANGED,
    )
    session.commit()


def pending_proposals(*, session: Session) -> list[User]:
    """Users with clinical roles waiting for a clinician's confirmation."""
    query = (
        select(User)
        .where(User.id.in_(select(RoleProposal.user_id)), User.is_active.is_(True))
        .order_by(User.email)
    )
    return list(session.scalars(query))


def decide_proposal(*, session: Session, user_id: int, clinician: User, confirm: bool) -> User:
    """A clinician confirms (the roles are then held) or declines (dropped) the proposal."""
    user = get_user(session=session, user_id=user_id)
    if not user.proposal_rows:
        raise UnprocessableError("no clinical role is waiting for confirmation for this user")
    if not clinician.has_role(Role.CLINICIAN) or not clinician.is_active:
        raise PermissionDeniedError("only a clinician may confirm a clinical role")
    if user.id == clinician.id:
        raise PermissionDeniedError("you cannot confirm roles of your own account")
    if any(row.proposed_by_id == clinician.id for row in user.proposal_rows):
        raise PermissionDeniedError("the proposal must be confirmed by another clinician")
    before = user_snapshot(user)
    if confirm:
        user.roles = user.roles | user.proposed_roles
    user.proposal_rows = []
    record_event(
        session,
        actor=clinician,
        action="update",
        entity_type="user",
        entity_id=user.id,
        old=before,
        new=user_snapshot(user),
        detail=ROLES_CONFIRMED if confirm else ROLES_DECLINED,
    )
    session.commit()
    return user
