"""Request bodies are refused before they are read, and must arrive in time.

A request with a body and no credentials at all (no bearer token, no session cookie)
gets 401 before a byte of its body is read, except on the few routes that take one
anonymously (the log-in); whether the credentials are valid is checked later, as
usual. A body over its route's limit (uploads: ``upload_max_bytes``; every other body,
JSON or form: ``json_max_bytes``) gets 413 on its declared length, or as soon as the
streamed bytes pass the limit. The whole body must arrive within
``body_read_timeout_s``, or the answer is 408: a client trickling a body (slow-loris)
cannot hold a connection and a server thread for ever.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Collection

from fastapi import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.web.size_limit import too_large as upload_too_large

BODY_METHODS = frozenset({"POST", "PUT", "PATCH"})
UPLOAD_TYPE = "multipart/form-data"


def too_large(limit_bytes: int, *, is_upload: bool) -> HTTPException:
    if is_upload:
        return upload_too_large(limit_bytes)
    return HTTPException(
        status_code=413, detail=f"the request body exceeds the limit of {limit_bytes} bytes"
    )


def too_slow(timeout_s: float) -> HTTPException:
    return HTTPException(
        status_code=408, detail=f"the request body did not arrive within {timeout_s:g} s"
    )


def limited_receive(
    receive: Receive, limit_bytes: int, timeout_s: float, *, is_upload: bool
) -> Receive:
    """``receive`` that counts the body against ``limit_bytes`` and the clock."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    received = 0
    complete = False

    async def limited() -> Message:
        nonlocal received, complete
        if complete:
            return await receive()  # after the body: waiting for a disconnect is fine
        try:
            message = await asyncio.wait_for(receive(), max(deadline - loop.time(), 0.0))
        except TimeoutError:
            raise too_slow(timeout_s) from None
        if message["type"] == "http.request":
            received += len(message.get("body", b""))
            if received > limit_bytes:
                raise too_large(limit_bytes, is_upload=is_upload)
            complete = not message.get("more_body", False)
        return message

    return limited


class BodyLimits:
    """The ASGI middleware; ``credential_cookie`` names the session cookie and
    ``anonymous_paths`` the routes that take a body without credentials."""

    def __init__(
        self, app: ASGIApp, *, credential_cookie: str, anonymous_paths: Collection[str]
    ) -> None:
        self.app = app
        self.cookie = credential_cookie.encode()
        self.anonymous_paths = frozenset(anonymous_paths)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in BODY_METHODS:
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        declared = headers.get(b"content-length", b"")
        chunked = b"chunked" in headers.get(b"transfer-encoding", b"").lower()
        if not chunked and declared in (b"", b"0"):
            await self.app(scope, receive, send)
            return
        if scope["path"] not in self.anonymous_paths and not self._has_credentials(headers):
            await refuse(
                send,
                401,
                "not_authenticated",
                "log in before sending a request body",
                ((b"www-authenticate", b"Bearer"),),
            )
            return
        settings = scope["app"].state.settings
        is_upload = headers.get(b"content-type", b"").lower().startswith(UPLOAD_TYPE.encode())
        limit_bytes = settings.upload_max_bytes if is_upload else settings.json_max_bytes
        if declared.isdigit() and int(declared) > limit_bytes:
            refusal = too_large(limit_bytes, is_upload=is_upload)
            await refuse(send, 413, "payload_too_large", str(refusal.detail))
            return
        timeout_s = settings.body_read_timeout_s
        limited = limited_receive(receive, limit_bytes, timeout_s, is_upload=is_upload)
        await self.app(scope, limited, send)

    def _has_credentials(self, headers: dict[bytes, bytes]) -> bool:
        if headers.get(b"authorization", b"").lower().startswith(b"bearer "):
            return True
        return any(
            part.strip().startswith(self.cookie + b"=")
            for part in headers.get(b"cookie", b"").split(b";")
        )


async def refuse(
    send: Send,
    status: int,
    code: str,
    message: str,
    extra: tuple[tuple[bytes, bytes], ...] = (),
) -> None:
    """Answer at once, unread body and all; the connection is closed after the answer."""
    body = json.dumps({"code": code, "detail": message}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),
                *extra,
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})
