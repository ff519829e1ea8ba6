"""Every router of server-rendered pages, mounted in order, and what every template may use.

A domain's own forms come before the pages composed from several domains: a form's fixed
path (``/patients/new``) must be matched before a page's path with an id in its place.
"""

from __future__ import annotations

from fastapi import FastAPI

from app.analysis.views import router as analysis_pages
from app.audit_log.views import router as audit_pages
from app.exports.views import router as export_pages
from app.identity.roles import Role
from app.identity.views import router as identity_pages
from app.pages.analysis import router as analysis_page
from app.pages.patient import router as patient_page
from app.pages.visit import router as visit_page
from app.patients.views import router as patient_forms
from app.planning.views import router as planning_pages
from app.simulations.views import router as simulation_pages
from app.uploads.views import router as upload_pages
from app.visits.views import router as visit_forms
from app.web.static import mount_static
from app.web.templates import environment

PAGE_ROUTERS = (
    identity_pages,
    patient_forms,
    patient_page,
    visit_forms,
    visit_page,
    upload_pages,
    analysis_pages,
    analysis_page,
    simulation_pages,
    planning_pages,
    export_pages,
    audit_pages,
)


def mount_pages(app: FastAPI) -> None:
    """The pages, the static files, and the roles the templates check a user for."""
    environment.globals["Role"] = Role
    for router in PAGE_ROUTERS:
        app.include_router(router)
    mount_static(app)
