"""A patient's secret date shift: how far back every date of theirs moves where the viewer
may not see the real ones (the admins' pseudonymous API, the date-shifted research export),
as REDCap's de-identified export does. The same patient moves by the same whole number of
days everywhere while the secret key stays, so intervals between visits are kept."""

from __future__ import annotations

import hashlib
import hmac
from datetime import datetime, timedelta

SHIFT_DAYS = 365  # offsets 0 … 364
SHIFT_CONTEXT = b"chamberlab REDCap date shift"


def date_shift_days(patient_id: int, secret_key: str) -> int:
    """The patient's secret shift: an HMAC of the id under a key derived from the secret."""
    key = hmac.new(secret_key.encode(), SHIFT_CONTEXT, hashlib.sha256).digest()
    digest = hmac.new(key, str(patient_id).encode(), hashlib.sha256).digest()
    return int.from_bytes(digest[:8], "big") % SHIFT_DAYS


def shifted(moment: datetime, patient_id: int, secret_key: str) -> datetime:
    """``moment`` moved back by the patient's shift."""
    return moment - timedelta(days=date_shift_days(patient_id, secret_key))


def unshifted(moment: datetime, patient_id: int, secret_key: str) -> datetime:
    """The real moment of a shifted one (to filter by what the viewer was shown)."""
    return moment + timedelta(days=date_shift_days(patient_id, secret_key))
