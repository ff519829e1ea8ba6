"""The FastAPI application: every domain's API under ``/api/v1``, the pages, the job kinds
the dispatcher runs, and the error answers (JSON for the API, pages for browsers)."""

from __future__ import annotations

import gc
import logging

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from sqlalchemy.exc import IntegrityError, InterfaceError, OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from starlette.exceptions import HTTPException

from app.analysis.api import recording_router as recording_runs_router
from app.analysis.api import router as analysis_router
from app.audit.chain import use_audit_key
from app.audit_log.api import router as audit_router
from app.audit_log.refusals import audit_refusal
from app.core.config import Settings, get_settings
from app.core.errors import AuthenticationError, DomainError, TooManyAttemptsError
from app.core.schemas import ErrorBody
from app.exports.api import router as exports_router
from app.identity.api import auth_router, users_router
from app.identity.cookies import SESSION_COOKIE
from app.job_kinds import JOB_KINDS
from app.patients.api import router as patients_router
from app.planning.api import router as planning_router
from app.recordings.api import router as recordings_router
from app.recordings.file_check import FILE_CHECKER
from app.recordings.service import DuplicateRecordingError
from app.removal.api import router as removal_router
from app.shell.errors import error_page, is_page_request
from app.shell.pages import mount_pages
from app.simulations.api import router as simulations_router
from app.trends.api import router as trends_router
from app.uploads.api import router as uploads_router
from app.uploads.slots import UploadSlots
from app.visits.api import router as visits_router
from app.web.api_docs import mount_api_docs
from app.web.body_limits import BodyLimits
from app.web.headers import SecurityHeaders
from estimator import __version__

API_PREFIX = "/api/v1"
DOCS_URL = f"{API_PREFIX}/docs"

ROUTERS = (
    auth_router,
    users_router,
    patients_router,
    visits_router,
    audit_router,
    uploads_router,
    recordings_router,
    recording_runs_router,
    removal_router,
    analysis_router,
    simulations_router,
    trends_router,
    exports_router,
    planning_router,
)

# Documented on every operation; each route's own answers come on top.
ERROR_RESPONSES: dict[int | str, dict[str, object]] = {
    401: {"model": ErrorBody, "description": "Not logged in, or the session has ended"},
    403: {"model": ErrorBody, "description": "The caller's roles do not allow this"},
    404: {"model": ErrorBody, "description": "No such record"},
}

logger = logging.getLogger("chamberlab.api")


def error_body(code: str, message: str) -> dict[str, str]:
    return {"code": code, "detail": message}


async def domain_error(request: Request, error: Exception) -> Response:
    assert isinstance(error, DomainError)
    await audit_refusal(request, error)
    if is_page_request(request):
        return error_page(request, error.status_code, error.message, error.code)
    headers = {"WWW-Authenticate": "Bearer"} if isinstance(error, AuthenticationError) else None
    if isinstance(error, TooManyAttemptsError) and error.retry_after_s:
        headers = {"Retry-After": str(error.retry_after_s)}
    return JSONResponse(
        error_body(error.code, error.message), status_code=error.status_code, headers=headers
    )


# Codes for the answers the framework itself gives (unknown path, upload too large, ...).
HTTP_CODES = {
    404: "not_found",
    405: "method_not_allowed",
    408: "request_timeout",
    413: "payload_too_large",
}
PAGE_MESSAGES = {
    404: "There is no such page, or the record it showed no longer exists.",
    405: "This address cannot be used that way.",
}


def invalid_fields_message(error: RequestValidationError) -> str:
    fields = sorted({str(problem["loc"][-1]) for problem in error.errors() if problem.get("loc")})
    named = ", ".join(fields) if fields else "the request"
    return f"These values could not be used: {named}. Go back, correct them and try again."


async def http_error(request: Request, error: Exception) -> Response:
    assert isinstance(error, HTTPException)
    if is_page_request(request):
        return error_page(
            request, error.status_code, PAGE_MESSAGES.get(error.status_code, str(error.detail))
        )
    code = HTTP_CODES.get(error.status_code, "http_error")
    return JSONResponse(
        error_body(code, str(error.detail)), status_code=error.status_code, headers=error.headers
    )


async def invalid_request(request: Request, error: Exception) -> Response:
    assert isinstance(error, RequestValidationError)
    if is_page_request(request):
        return error_page(request, 422, invalid_fields_message(error))
    # FastAPI's list of field errors, with the same "code" key as every other error answer.
    body = {"code": "invalid_request", "detail": jsonable_encoder(error.errors())}
    return JSONResponse(body, status_code=422)


async def integrity_error(request: Request, error: Exception) -> Response:
    # The constraint name is enough for the log; the client learns only that it conflicts.
    logger.info("integrity error: %s", getattr(error, "orig", error))
    if is_page_request(request):
        return error_page(request, 409, "the change conflicts with existing data")
    return JSONResponse(
        error_body("conflict", "the change conflicts with existing data"), status_code=409
    )


DATABASE_UNAVAILABLE = "the database cannot be reached just now; please try again in a moment"
SERVER_BUSY = "chamberlab is too busy to answer just now; please try again in a moment"
RETRY_AFTER_S = "5"


def unavailable(request: Request, code: str, message: str) -> Response:
    """503 with Retry-After: the request could not be served now, and may be sent again."""
    headers = {"Retry-After": RETRY_AFTER_S}
    if is_page_request(request):
        page = error_page(request, 503, message)
        page.headers.update(headers)
        return page
    return JSONResponse(error_body(code, message), status_code=503, headers=headers)


async def database_unavailable(request: Request, error: Exception) -> Response:
    # A lost connection or a restarting server: the pool reconnects by itself (pre-ping).
    # The driver's message only: the statement's parameters may hold patient data.
    reason = (str(getattr(error, "orig", error)).splitlines() or ["no message"])[0]
    logger.warning("database unavailable on %s %s: %s", request.method, request.url.path, reason)
    return unavailable(request, "database_unavailable", DATABASE_UNAVAILABLE)


async def server_busy(request: Request, error: Exception) -> Response:
    # Every pooled connection stayed in use for the pool's whole timeout.
    logger.warning("no database connection free on %s %s", request.method, request.url.path)
    return unavailable(request, "server_busy", SERVER_BUSY)


async def duplicate_recording(request: Request, error: Exception) -> Response:
    assert isinstance(error, DuplicateRecordingError)
    if is_page_request(request):
        return error_page(request, error.status_code, error.message)
    body = {
        **error_body(error.code, error.message),
        "existing_recording_id": error.existing_recording_id,
    }
    return JSONResponse(body, status_code=error.status_code)


async def unexpected_error(request: Request, _error: Exception) -> Response:
    logger.exception("unhandled error on %s %s", request.method, request.url.path)
    if is_page_request(request):
        return error_page(request, 500, "the page could not be shown because of an internal error")
    return JSONResponse(error_body("internal_error", "internal server error"), status_code=500)


def create_app(settings: Settings | None = None) -> FastAPI:
    app = FastAPI(
        title="chamberlab clinical records",
        version=__version__,
        description="Patients, visits, chamber-test recordings and their tissue analysis.",
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url=None,  # served by mount_api_docs, without a CDN
        redoc_url=None,
    )
    mount_api_docs(app, docs_url=DOCS_URL)
    app.state.settings = settings or get_settings()
    use_audit_key(app.state.settings)
    app.state.job_kinds = JOB_KINDS  # what the dispatcher runs (app_dispatcher)
    app.state.upload_slots = UploadSlots(app.state.settings.upload_concurrency)
    FILE_CHECKER.configure(
        processes=app.state.settings.upload_check_processes,
        time_limit_s=app.state.settings.upload_check_time_limit_s,
    )
    for router in ROUTERS:
        app.include_router(router, prefix=API_PREFIX, responses=ERROR_RESPONSES)
    mount_pages(app)
    app.add_middleware(SecurityHeaders)
    app.add_middleware(
        BodyLimits,
        credential_cookie=SESSION_COOKIE,
        anonymous_paths=("/login", f"{API_PREFIX}/auth/login"),
    )
    app.add_exception_handler(DomainError, domain_error)
    app.add_exception_handler(HTTPException, http_error)
    app.add_exception_handler(RequestValidationError, invalid_request)
    app.add_exception_handler(DuplicateRecordingError, duplicate_recording)
    app.add_exception_handler(IntegrityError, integrity_error)
    app.add_exception_handler(OperationalError, database_unavailable)
    app.add_exception_handler(InterfaceError, database_unavailable)
    app.add_exception_handler(PoolTimeout, server_busy)
    app.add_exception_handler(Exception, unexpected_error)
    return app


SERVER_FACTORY = "app.main:server_app"


def server_app(settings: Settings | None = None) -> FastAPI:
    """The app as a server process runs it (``uvicorn --factory app.main:server_app``).

    Everything built until now (modules, the app, its routes) lives as long as the
    process: frozen, the garbage collector stops scanning it. Unfrozen, a full
    collection walks a quarter of a million objects, about 0.1 s in which the
    process serves nobody, every few seconds under load.
    """
    app = create_app(settings)
    FILE_CHECKER.start()
    gc.collect()
    gc.freeze()
    return app
