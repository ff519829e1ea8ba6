"""What the API accepts and returns about users. Password hashes never leave the server."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from pydantic import AfterValidator, BaseModel, Field, StringConstraints

from app.core.schemas import ReadSchema, text
from app.core.security import MIN_PASSWORD_LENGTH
from app.users.roles import Role

MAX_PASSWORD_LENGTH = 1024


def _distinct_roles(roles: list[Role]) -> list[Role]:
    return sorted(set(roles))


Email = Annotated[
    text(254),
    StringConstraints(to_lower=True, pattern=r"^[^@\s]+@[^@\s]+\.[^@\s]+$"),
]
Password = Annotated[str, Field(min_length=MIN_PASSWORD_LENGTH, max_length=MAX_PASSWORD_LENGTH)]
Roles = Annotated[list[Role], Field(min_length=1), AfterValidator(_distinct_roles)]


class UserCreate(BaseModel):
    email: Email
    name: text(200)
    roles: Roles
    password: Password


class UserUpdate(BaseModel):
    name: text(200) | None = None
    roles: Roles | None = None
    is_active: bool | None = None
    password: Password | None = None


class UserRead(ReadSchema):
    id: int
    email: str
    name: str
    roles: Annotated[list[Role], AfterValidator(_distinct_roles)]
    is_active: bool
    created_at: datetime
    last_login_at: datetime | None
