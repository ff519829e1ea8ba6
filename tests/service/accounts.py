"""Users of each role for the service tests, created as ``chamberlab create-user`` does."""

from __future__ import annotations

import itertools
import uuid
from dataclasses import dataclass

from fastapi.testclient import TestClient
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.db import session_factory
from app.identity.models import User, UserRole
from app.identity.roles import Role
from app.identity.schemas import UserCreate
from app.identity.service import create_user, decide_proposal

TEST_PASSWORD = "tidal quince harbour lamp"

# The role combinations the matrix and the per-role tests run as.
ROLE_SETS: dict[str, tuple[Role, ...]] = {
    "clinician": (Role.CLINICIAN,),
    "therapist": (Role.THERAPIST,),
    "admin": (Role.ADMIN,),
    "admin_clinician": (Role.ADMIN, Role.CLINICIAN),
}


@dataclass(frozen=True)
class Account:
    """A user that exists in the database, with its password and a live bearer token."""

    user: User
    password: str
    token: str

    @property
    def headers(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.token}"}


_client_numbers = itertools.count(1)


def next_client_address() -> str:
    """An address of its own for a test client: failed log-ins are throttled per address."""
    number = next(_client_numbers)
    return f"10.{number >> 16 & 255}.{number >> 8 & 255}.{number & 255}"


def unique_email(label: str) -> str:
    return f"{label}-{uuid.uuid4().hex[:10]}@clinic.test"


def first_clinician(session: Session, other_than: int) -> User:
    query = (
        select(User)
        .join(UserRole, UserRole.user_id == User.id)
        .where(UserRole.role == Role.CLINICIAN.value, User.id != other_than)
        .where(User.is_active.is_(True))
        .order_by(User.id)
    )
    return session.scalars(query).first()


def add_user(database_url: str, roles: tuple[Role, ...], *, label: str = "user") -> User:
    """Create a user as ``chamberlab create-user`` does; where it only proposed a clinical
    role (a clinician exists already), the first clinician confirms it, as on their page."""
    data = UserCreate(
        email=unique_email(label), name=f"Test {label}", roles=list(roles), password=TEST_PASSWORD
    )
    with session_factory(database_url)() as session:
        user = create_user(session=session, data=data, actor=None)
        if user.proposed_roles:
            confirmer = first_clinician(session, other_than=user.id)
            user = decide_proposal(
                session=session, user_id=user.id, clinician=confirmer, confirm=True
            )
        return user


def log_in(client: TestClient, email: str, password: str = TEST_PASSWORD) -> str:
    """Log ``client`` in (cookie jar and CSRF header, as a page would); the bearer token."""
    response = client.post("/api/v1/auth/login", json={"email": email, "password": password})
    assert response.status_code == 200, response.text
    client.headers["X-CSRF-Token"] = response.json()["csrf_token"]
    return response.json()["token"]
