"""The patient form: a patient's values as the edit form shows them."""

from __future__ import annotations

from app.patients.models import Patient
from app.patients.service import PATIENT_FIELDS


def patient_values(patient: Patient) -> dict[str, str]:
    """The patient's fields as the edit form shows them."""
    return {
        name: "" if getattr(patient, name) is None else str(getattr(patient, name))
        for name in PATIENT_FIELDS
    }
