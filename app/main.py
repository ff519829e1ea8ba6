"""The FastAPI application: every domain router under ``/api/v1`` and JSON error answers."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import IntegrityError
from starlette.exceptions import HTTPException

from app.analysis.api import router as analysis_router
from app.audit.api import router as audit_router
from app.auth.api import router as auth_router
from app.core.config import Settings, get_settings
from app.core.errors import AuthenticationError, DomainError
from app.core.schemas import ErrorBody
from app.exports.api import router as exports_router
from app.patients.api import router as patients_router
from app.recordings.api import router as recordings_router
from app.trends.api import router as trends_router
from app.users.api import router as users_router
from app.visits.api import router as visits_router
from estimator import __version__

API_PREFIX = "/api/v1"

ROUTERS = (
    auth_router,
    users_router,
    patients_router,
    visits_router,
    audit_router,
    recordings_router,
    analysis_router,
    trends_router,
    exports_router,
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


async def domain_error(_request: Request, error: Exception) -> JSONResponse:
    assert isinstance(error, DomainError)
    headers = {"WWW-Authenticate": "Bearer"} if isinstance(error, AuthenticationError) else None
    return JSONResponse(
        error_body(error.code, error.message), status_code=error.status_code, headers=headers
    )


# Codes for the answers the framework itself gives (unknown path, upload too large, ...).
HTTP_CODES = {404: "not_found", 405: "method_not_allowed", 413: "payload_too_large"}


async def http_error(_request: Request, error: Exception) -> JSONResponse:
    assert isinstance(error, HTTPException)
    code = HTTP_CODES.get(error.status_code, "http_error")
    return JSONResponse(
        error_body(code, str(error.detail)), status_code=error.status_code, headers=error.headers
    )


async def invalid_request(_request: Request, error: Exception) -> JSONResponse:
    assert isinstance(error, RequestValidationError)
    # FastAPI's list of field errors, with the same "code" key as every other error answer.
    body = {"code": "invalid_request", "detail": jsonable_encoder(error.errors())}
    return JSONResponse(body, status_code=422)


async def integrity_error(_request: Request, error: Exception) -> JSONResponse:
    # The constraint name is enough for the log; the client learns only that it conflicts.
    logger.info("integrity error: %s", getattr(error, "orig", error))
    return JSONResponse(
        error_body("conflict", "the change conflicts with existing data"), status_code=409
    )


async def unexpected_error(request: Request, _error: Exception) -> JSONResponse:
    logger.exception("unhandled error on %s %s", request.method, request.url.path)
    return JSONResponse(error_body("internal_error", "internal server error"), status_code=500)


def create_app(settings: Settings | None = None) -> FastAPI:
    app = FastAPI(
        title="chamberlab clinical records",
        version=__version__,
        description="Patients, visits, chamber-test recordings and their tissue analysis.",
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url=f"{API_PREFIX}/docs",
        swagger_ui_oauth2_redirect_url=f"{API_PREFIX}/docs/oauth2-redirect",
        redoc_url=None,
    )
    app.state.settings = settings or get_settings()
    for router in ROUTERS:
        app.include_router(router, prefix=API_PREFIX, responses=ERROR_RESPONSES)
    app.add_exception_handler(DomainError, domain_error)
    app.add_exception_handler(HTTPException, http_error)
    app.add_exception_handler(RequestValidationError, invalid_request)
    app.add_exception_handler(IntegrityError, integrity_error)
    app.add_exception_handler(Exception, unexpected_error)
    return app
