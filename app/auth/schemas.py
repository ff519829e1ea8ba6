"""Log-in request and answer."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, Field

from app.core.schemas import text
from app.users.schemas import MAX_PASSWORD_LENGTH, UserRead


class LoginRequest(BaseModel):
    email: text(254)
    password: Annotated[str, Field(min_length=1, max_length=MAX_PASSWORD_LENGTH)]


class LoginResponse(BaseModel):
    token: str = Field(description="Bearer token for scripts; browsers use the session cookie")
    token_type: Literal["bearer"] = "bearer"
    expires_at: datetime = Field(description="Absolute expiry; idle sessions end earlier")
    csrf_token: str = Field(
        description="Send as X-CSRF-Token with form-encoded or bodiless POSTs that rely on the "
        "session cookie (not needed with the bearer token)"
    )
    user: UserRead
