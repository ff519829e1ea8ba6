"""Every router of server-rendered pages, in the order they are mounted."""

from __future__ import annotations

from app.analysis.views import router as analysis_pages
from app.audit.views import router as audit_pages
from app.auth.views import router as auth_pages
from app.exports.views import router as export_pages
from app.patients.views import router as patient_pages
from app.recordings.views import router as recording_pages
from app.simulations.views import router as simulation_pages
from app.users.views import router as user_pages
from app.visits.views import router as visit_pages

PAGE_ROUTERS = (
    auth_pages,
    patient_pages,
    visit_pages,
    recording_pages,
    analysis_pages,
    simulation_pages,
    user_pages,
    export_pages,
    audit_pages,
)
