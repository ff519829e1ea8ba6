"""Static files: our own CSS and scripts, and the plotly.js that ships inside the plotly wheel.

Nothing is fetched from a CDN: clinics are often offline. Text assets go out gzipped
(plotly.js: 4.8 MB, about a third of that compressed), each compressed once per process
and kept in memory. Versioned URLs (the vendor files, named by their wheel's version,
and our own files asked for with ``?v=`` and their content hash, see ``static_url``) are
cached by the browser for a year; any other asks the server again (ETag) before use.
"""

from __future__ import annotations

import gzip
import hashlib
import threading
from functools import cache
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.types import Scope

from app.web.paths import PLOTLY_JS, PLOTLY_URL, STATIC_DIR

CACHE_FOREVER = "public, max-age=31536000, immutable"
REVALIDATE = "no-cache"
COMPRESSIBLE = frozenset({".js", ".css", ".svg", ".json", ".html", ".txt", ".map"})
GZIP_LEVEL = 9
_compressing = threading.Lock()


@cache
def content_version(path: str) -> str:
    """A short hash of a static file's content, for its versioned URL."""
    return hashlib.sha256((STATIC_DIR / path).read_bytes()).hexdigest()[:12]


def static_url(path: str) -> str:
    """``/static/css/app.css?v=…``: cached for a year, and a new URL when the file changes."""
    return f"/static/{path}?v={content_version(path)}"


@cache
def _gzipped(path: Path, mtime_ns: int) -> bytes:
    # Keyed by the modification time too, so that an edited file is compressed anew.
    return gzip.compress(path.read_bytes(), compresslevel=GZIP_LEVEL, mtime=0)


def gzipped(path: Path) -> bytes:
    with _compressing:  # compressed once, however many ask at the same moment
        return _gzipped(path, path.stat().st_mtime_ns)


def accepts_gzip(request: Request) -> bool:
    encodings = request.headers.get("accept-encoding", "")
    return any(part.split(";")[0].strip() == "gzip" for part in encodings.split(","))


def compressed(request: Request, response: Response, path: Path) -> Response:
    """``response`` (a file's), gzipped where that helps and the browser takes it."""
    response.headers.append("Vary", "Accept-Encoding")
    if (
        not isinstance(response, FileResponse)
        or response.status_code != 200
        or path.suffix not in COMPRESSIBLE
        or not accepts_gzip(request)
    ):
        return response
    etag = response.headers.get("etag", "").rstrip('"') + '-gzip"'
    headers = {
        "Content-Encoding": "gzip",
        "Vary": "Accept-Encoding",
        "ETag": etag,
        "Cache-Control": response.headers.get("cache-control", REVALIDATE),
    }
    if request.headers.get("if-none-match") == etag:
        return Response(status_code=304, headers=headers)
    return Response(gzipped(path), media_type=response.media_type, headers=headers)


class CompressedStatic(StaticFiles):
    """StaticFiles, gzipped, with the cache lifetime its URL allows."""

    def __init__(self, *, directory: Path, versioned: bool) -> None:
        super().__init__(directory=directory)
        self.root = directory
        self.versioned = versioned

    async def get_response(self, path: str, scope: Scope) -> Response:
        response = await super().get_response(path, scope)
        request = Request(scope)
        forever = self.versioned or "v" in request.query_params
        response.headers["Cache-Control"] = CACHE_FOREVER if forever else REVALIDATE
        return compressed(request, response, self.root / path)


def plotly_js(request: Request) -> Response:
    response = FileResponse(
        PLOTLY_JS, media_type="text/javascript", headers={"Cache-Control": CACHE_FOREVER}
    )
    return compressed(request, response, PLOTLY_JS)


def mount_static(app: FastAPI) -> None:
    app.add_api_route(PLOTLY_URL, plotly_js, methods=["GET"], include_in_schema=False)
    app.mount("/static", CompressedStatic(directory=STATIC_DIR, versioned=False), name="static")
