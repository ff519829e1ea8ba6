"""A patient. Name, date of birth, hospital number and notes identify; exports never show them."""

from __future__ import annotations

from datetime import date, datetime
from enum import StrEnum

from sqlalchemy import CheckConstraint, ForeignKey, Index, String, Text, func
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import Base, utcnow


class Sex(StrEnum):
    FEMALE = "female"
    MALE = "male"
    OTHER = "other"
    UNKNOWN = "unknown"


class IslStage(StrEnum):
    """International Society of Lymphology stage."""

    STAGE_0 = "0"
    STAGE_I = "I"
    STAGE_II = "II"
    STAGE_III = "III"


class AffectedSide(StrEnum):
    LEFT = "left"
    RIGHT = "right"
    BOTH = "both"


def values_in(column: str, enum: type[StrEnum]) -> str:
    """SQL check text: ``column`` holds one of the enum's values."""
    return f"{column} IN ({', '.join(repr(member.value) for member in enum)})"


IDENTIFYING_FIELDS = ("name", "date_of_birth", "hospital_number", "notes")


class Patient(Base):
    __tablename__ = "patient"
    __table_args__ = (
        CheckConstraint(values_in("sex", Sex), name="sex"),
        CheckConstraint(values_in("stage", IslStage), name="stage"),
        CheckConstraint(values_in("affected_side", AffectedSide), name="affected_side"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    study_code: Mapped[str] = mapped_column(String(32), unique=True)
    name: Mapped[str] = mapped_column(String(200))
    date_of_birth: Mapped[date | None]
    hospital_number: Mapped[str | None] = mapped_column(String(64), unique=True)
    sex: Mapped[str] = mapped_column(String(10))
    diagnosis: Mapped[str] = mapped_column(String(120), index=True)
    stage: Mapped[str] = mapped_column(String(3), index=True)
    affected_side: Mapped[str] = mapped_column(String(5))
    notes: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("user_account.id"))


# Study codes are one namespace regardless of case ("P-ab" and "p-AB" are the same code).
Index("uq_patient_study_code_lower", func.lower(Patient.study_code), unique=True)
