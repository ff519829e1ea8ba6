"""Errors that the API turns into JSON answers with a status code, and the settings error.

Nothing here imports pydantic or the web stack, so the command line can name
these errors at start without loading either.
"""

from __future__ import annotations


class ConfigurationError(RuntimeError):
    """The settings cannot run the service (e.g. production with the default secret)."""


class DomainError(Exception):
    """A request that cannot be served as asked; ``message`` is safe to show the client.

    Each subclass names its HTTP status and stable code in its class line.
    """

    status_code = 400
    code = "bad_request"

    def __init_subclass__(cls, *, status_code: int, code: str, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        cls.status_code = status_code
        cls.code = code

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class NotFoundError(DomainError, status_code=404, code="not_found"):
    """No such record (or none the caller may know of)."""


class AuthenticationError(DomainError, status_code=401, code="not_authenticated"):
    """Not logged in, wrong credentials, or the session has ended."""


class PermissionDeniedError(DomainError, status_code=403, code="forbidden"):
    """The caller's roles do not allow this."""


class ConflictError(DomainError, status_code=409, code="conflict"):
    """The change clashes with existing data, e.g. a study code already taken."""


class UnprocessableError(DomainError, status_code=422, code="unprocessable"):
    """Well-formed but unusable input: a bad file, an impossible geometry."""


class TooManyAttemptsError(DomainError, status_code=429, code="too_many_attempts"):
    """Logins refused for a while after repeated failures."""

    retry_after_s: int | None = None
