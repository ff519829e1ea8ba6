"""The patient form: its fields, and a patient's values as the edit form shows them."""

from __future__ import annotations

from app.patients.models import Patient

PATIENT_FIELDS = (
    "study_code",
    "name",
    "date_of_birth",
    "hospital_number",
    "sex",
    "diagnosis",
    "stage",
    "affected_side",
    "notes",
)


def patient_values(patient: Patient) -> dict[str, str]:
    """The patient's fields as the edit form shows them."""
    return {
        name: "" if getattr(patient, name) is None else str(getattr(patient, name))
        for name in PATIENT_FIELDS
    }
