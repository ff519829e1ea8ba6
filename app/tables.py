"""Every table of the service, on one metadata: what Alembic compares and backups copy.

Importing a domain's models registers its tables on ``Base.metadata``; this module
imports all of them, so that ``schema()`` holds the whole schema whichever part of the
service was loaded before. A new table's model module is added here.
"""

from __future__ import annotations

from sqlalchemy import MetaData

from app.analysis.models import AnalysisRun
from app.audit.models import AuditEvent
from app.core.db import Base
from app.identity.models import User, UserRole, UserSession
from app.patients.models import Patient
from app.planning.models import TreatmentPlan
from app.recordings.models import Recording
from app.simulations.models import SimulationRun
from app.visits.models import Visit

MODELS = (
    User,
    UserRole,
    UserSession,
    Patient,
    Visit,
    AuditEvent,
    Recording,
    AnalysisRun,
    SimulationRun,
    TreatmentPlan,
)


def schema() -> MetaData:
    """The metadata of every table of the service."""
    return Base.metadata
