"""Domain errors that the API turns into JSON answers with a status code."""

from __future__ import annotations


class DomainError(Exception):
    """A request that cannot be served as asked; ``message`` is safe to show the client."""

    status_code = 400
    code = "bad_request"

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class NotFoundError(DomainError):
    status_code = 404
    code = "not_found"


class AuthenticationError(DomainError):
    status_code = 401
    code = "not_authenticated"


class PermissionDeniedError(DomainError):
    status_code = 403
    code = "forbidden"


class ConflictError(DomainError):
    status_code = 409
    code = "conflict"


class PayloadTooLargeError(DomainError):
    status_code = 413
    code = "payload_too_large"


class UnprocessableError(DomainError):
    status_code = 422
    code = "unprocessable"


class TooManyAttemptsError(DomainError):
    status_code = 429
    code = "too_many_attempts"
