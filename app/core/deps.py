"""Request-scoped dependencies that are not about a particular domain."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from app.core.config import Settings


async def request_settings(request: Request) -> Settings:
    """The settings the running app was created with (async: no I/O, no thread needed)."""
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(request_settings)]
