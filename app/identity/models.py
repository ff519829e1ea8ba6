"""A user, the set of roles it holds and the clinical roles proposed for it, its log-in
sessions (an opaque token, kept only as its hash, with idle and absolute expiry), and the
failed log-in counts that throttle guessing."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import CheckConstraint, ForeignKey, String
from sqlalchemy.orm import Mapped, mapped_column, relationship

from app.core.db import Base, utcnow
from app.identity.roles import CLINICAL_ROLES, Role

ROLE_VALUES = ", ".join(f"'{role.value}'" for role in Role)
CLINICAL_ROLE_VALUES = ", ".join(f"'{role.value}'" for role in sorted(CLINICAL_ROLES))


class UserRole(Base):
    __tablename__ = "user_role"
    __table_args__ = (CheckConstraint(f"role IN ({ROLE_VALUES})", name="role"),)

    user_id: Mapped[int] = mapped_column(
        ForeignKey("user_account.id", ondelete="CASCADE"), primary_key=True
    )
    role: Mapped[str] = mapped_column(String(20), primary_key=True)


class RoleProposal(Base):
    """A clinical role an admin proposed for a user; held only once a clinician confirms."""

    __tablename__ = "role_proposal"
    __table_args__ = (CheckConstraint(f"role IN ({CLINICAL_ROLE_VALUES})", name="role"),)

    user_id: Mapped[int] = mapped_column(
        ForeignKey("user_account.id", ondelete="CASCADE"), primary_key=True
    )
    role: Mapped[str] = mapped_column(String(20), primary_key=True)
    proposed_by_id: Mapped[int | None] = mapped_column(
        ForeignKey("user_account.id", ondelete="SET NULL")
    )
    proposed_at: Mapped[datetime] = mapped_column(default=utcnow)


class User(Base):
    __tablename__ = "user_account"

    id: Mapped[int] = mapped_column(primary_key=True)
    email: Mapped[str] = mapped_column(String(254), unique=True)
    name: Mapped[str] = mapped_column(String(200))
    is_active: Mapped[bool] = mapped_column(default=True)
    password_hash: Mapped[str] = mapped_column(String(255))
    # Set when an admin chose the password (creation or reset): it must be changed first.
    password_must_change: Mapped[bool] = mapped_column(default=False)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_login_at: Mapped[datetime | None]

    role_rows: Mapped[list[UserRole]] = relationship(
        cascade="all, delete-orphan", lazy="selectin", order_by=UserRole.role
    )
    proposal_rows: Mapped[list[RoleProposal]] = relationship(
        cascade="all, delete-orphan",
        lazy="selectin",
        order_by=RoleProposal.role,
        foreign_keys=[RoleProposal.user_id],
    )

    @property
    def roles(self) -> frozenset[Role]:
        return frozenset(Role(row.role) for row in self.role_rows)

    @roles.setter
    def roles(self, roles: frozenset[Role] | set[Role] | list[Role]) -> None:
        wanted = {Role(role) for role in roles}
        self.role_rows = [row for row in self.role_rows if Role(row.role) in wanted] + [
            UserRole(role=role.value) for role in sorted(wanted - self.roles)
        ]

    def has_role(self, role: Role) -> bool:
        return role in self.roles

    @property
    def is_clinical(self) -> bool:
        # The role texts as stored (a Role is its text): pages ask this once per row shown.
        return any(row.role in CLINICAL_ROLES for row in self.role_rows)

    @property
    def proposed_roles(self) -> frozenset[Role]:
        return frozenset(Role(row.role) for row in self.proposal_rows)


class UserSession(Base):
    __tablename__ = "user_session"

    id: Mapped[int] = mapped_column(primary_key=True)
    user_id: Mapped[int] = mapped_column(
        ForeignKey("user_account.id", ondelete="CASCADE"), index=True
    )
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_seen_at: Mapped[datetime] = mapped_column(default=utcnow)
    expires_at: Mapped[datetime]
    revoked_at: Mapped[datetime | None]

    user: Mapped[User] = relationship(lazy="joined")


class LoginThrottle(Base):
    """Failed log-ins counted under one key (an address, or an address and an e-mail), as its
    keyed hash: what was typed is never kept. The embedded mode's store; production uses Redis."""

    __tablename__ = "login_throttle"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    failures: Mapped[int]
    last_failure_at: Mapped[datetime]
    blocked_until: Mapped[datetime]
