"""The API's documentation page, Swagger UI served by chamberlab itself.

FastAPI's own page loads Swagger UI from a CDN and starts it with an inline script:
offline, and under our Content-Security-Policy (scripts from our origin only), it is
blank. Here the assets come from the ``fastapi-offline`` wheel under a versioned URL,
and ``api-docs.js`` (ours) starts Swagger UI on the schema named in the page.
"""

from __future__ import annotations

import html
from importlib.metadata import version
from pathlib import Path

import fastapi_offline
from fastapi import FastAPI, Request
from fastapi.responses import HTMLResponse

from app.web.static import CompressedStatic, static_url

SWAGGER_DIR = Path(fastapi_offline.__file__).parent / "static"
# Versioned by the wheel that ships the files: cached forever, replaced on upgrade.
SWAGGER_URL = f"/static/vendor/swagger-ui-{version('fastapi-offline')}"


def docs_page(title: str, openapi_url: str) -> str:
    return f"""<!doctype html>
<html lang="en">
<head>
  <meta charset="utf-8">
  <meta name="viewport" content="width=device-width, initial-scale=1">
  <title>{html.escape(title)} · API</title>
  <link rel="icon" href="{static_url("favicon.svg")}" type="image/svg+xml">
  <link rel="stylesheet" href="{SWAGGER_URL}/swagger-ui.css">
  <script src="{SWAGGER_URL}/swagger-ui-bundle.js" defer></script>
  <script src="{static_url("js/api-docs.js")}" defer></script>
</head>
<body>
  <div id="swagger-ui" data-openapi-url="{html.escape(openapi_url)}"></div>
</body>
</html>
"""


def mount_api_docs(app: FastAPI, *, docs_url: str) -> None:
    """The page at ``docs_url`` (create the app with ``docs_url=None``) and its assets."""
    page = docs_page(app.title, app.openapi_url or "")

    async def api_docs(_request: Request) -> HTMLResponse:
        return HTMLResponse(page)

    # A plain route, as FastAPI's own docs page is: no API operation, no login.
    app.add_route(docs_url, api_docs, methods=["GET"], include_in_schema=False)
    app.mount(
        SWAGGER_URL, CompressedStatic(directory=SWAGGER_DIR, versioned=True), name="swagger-ui"
    )
