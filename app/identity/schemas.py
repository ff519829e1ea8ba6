"""What the identity API accepts and answers: users, and the log-in. Password hashes never
leave the server."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, Field, StringConstraints

from app.core.schemas import ReadSchema, Text
from app.core.security import MIN_PASSWORD_LENGTH
from app.identity.password_policy import MAX_PASSWORD_LENGTH
from app.identity.roles import Role


def _distinct_roles(roles: list[Role]) -> list[Role]:
    return sorted(set(roles))


Email = Annotated[
    Annotated[str, Text(254)],
    StringConstraints(to_lower=True, pattern=r"^[^@\s]+@[^@\s]+\.[^@\s]+$"),
]
Password = Annotated[str, Field(min_length=MIN_PASSWORD_LENGTH, max_length=MAX_PASSWORD_LENGTH)]
Roles = Annotated[list[Role], Field(min_length=1), AfterValidator(_distinct_roles)]


class UserCreate(BaseModel):
    email: Email
    name: Annotated[str, Text(200)]
    roles: Roles
    password: Password


class UserUpdate(BaseModel):
    name: Annotated[str, Text(200)] | None = None
    roles: Roles | None = None
    is_active: bool | None = None
    password: Password | None = None


class UserRead(ReadSchema):
    id: int
    email: str
    name: str
    roles: Annotated[list[Role], AfterValidator(_distinct_roles)]
    proposed_roles: Annotated[
        list[Role],
        AfterValidator(_distinct_roles),
        Field(description="Clinical roles an admin proposed; held once a clinician confirms"),
    ]
    is_active: bool
    password_must_change: bool = Field(
        description="The password was set by an admin; it must be changed before anything else"
    )
    created_at: datetime
    last_login_at: datetime | None


class LoginRequest(BaseModel):
    email: Annotated[str, Text(254)]
    password: Annotated[str, Field(min_length=1, max_length=MAX_PASSWORD_LENGTH)]


class PasswordChange(BaseModel):
    current_password: Annotated[str, Field(min_length=1, max_length=MAX_PASSWORD_LENGTH)]
    new_password: Password


class LoginResponse(BaseModel):
    token: str = Field(description="Bearer token for scripts; browsers use the session cookie")
    token_type: Literal["bearer"] = "bearer"
    expires_at: datetime = Field(description="Absolute expiry; idle sessions end earlier")
    csrf_token: str = Field(
        description="Send as X-CSRF-Token with form-encoded or bodiless POSTs that rely on the "
        "session cookie (not needed with the bearer token)"
    )
    user: UserRead
