"""Static files: our own CSS and scripts, and the plotly.js that ships inside the plotly wheel.

Nothing is fetched from a CDN: clinics are often offline.
"""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from app.web.paths import PLOTLY_JS, PLOTLY_URL, STATIC_DIR

CACHE_FOREVER = "public, max-age=31536000, immutable"


def plotly_js() -> FileResponse:
    return FileResponse(
        PLOTLY_JS, media_type="text/javascript", headers={"Cache-Control": CACHE_FOREVER}
    )


def mount_static(app: FastAPI) -> None:
    app.add_api_route(PLOTLY_URL, plotly_js, methods=["GET"], include_in_schema=False)
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
