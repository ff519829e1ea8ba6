"""User management, for admins."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from app.auth.deps import AdminUser
from app.core.db import SessionDep
from app.core.schemas import EntityId, Page
from app.users import service
from app.users.schemas import UserCreate, UserRead, UserUpdate

router = APIRouter(prefix="/users", tags=["users"])


@router.get("", response_model=Page[UserRead])
def list_users(
    session: SessionDep,
    _admin: AdminUser,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> Page[UserRead]:
    users, total = service.list_users(session=session, limit=limit, offset=offset)
    items = [UserRead.model_validate(user) for user in users]
    return Page[UserRead](items=items, total=total, limit=limit, offset=offset)


@router.post("", response_model=UserRead, status_code=201)
def create_user(data: UserCreate, session: SessionDep, admin: AdminUser) -> UserRead:
    return UserRead.model_validate(service.create_user(session=session, data=data, actor=admin))


@router.get("/{user_id}", response_model=UserRead)
def get_user(user_id: EntityId, session: SessionDep, _admin: AdminUser) -> UserRead:
    return UserRead.model_validate(service.get_user(session=session, user_id=user_id))


@router.patch("/{user_id}", response_model=UserRead)
def update_user(
    user_id: EntityId, data: UserUpdate, session: SessionDep, admin: AdminUser
) -> UserRead:
    user = service.update_user(session=session, user_id=user_id, data=data, actor=admin)
    return UserRead.model_validate(user)
