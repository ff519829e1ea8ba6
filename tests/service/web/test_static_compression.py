"""Static assets go out compressed, and versioned URLs are cached for a year."""

from __future__ import annotations

import re
from collections.abc import Callable

from fastapi.testclient import TestClient

from app.web.api_docs import SWAGGER_URL
from app.web.paths import PLOTLY_JS, PLOTLY_URL, STATIC_DIR

GZIP = {"Accept-Encoding": "gzip, br"}


def test_plotly_js_is_gzipped_and_cached_for_good(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    client = make_client(sqlite_url)
    response = client.get(PLOTLY_URL, headers=GZIP)
    assert response.status_code == 200
    assert response.headers["content-encoding"] == "gzip"
    assert "Accept-Encoding" in response.headers["vary"]
    assert response.content == PLOTLY_JS.read_bytes()  # decompressed by the client
    sent = int(response.headers["content-length"])
    assert sent < 0.4 * PLOTLY_JS.stat().st_size
    assert response.headers["cache-control"] == "public, max-age=31536000, immutable"
    again = client.get(PLOTLY_URL, headers={**GZIP, "If-None-Match": response.headers["etag"]})
    assert again.status_code == 304 and again.content == b""

    plain = client.get(PLOTLY_URL, headers={"Accept-Encoding": "identity"})
    assert "content-encoding" not in plain.headers
    assert int(plain.headers["content-length"]) == PLOTLY_JS.stat().st_size


def test_own_assets_have_versioned_urls(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    client = make_client(sqlite_url)
    page = client.get("/login").text
    (css_url,) = re.findall(r'href="(/static/css/app\.css\?v=[0-9a-f]{12})"', page)
    versioned = client.get(css_url, headers=GZIP)
    assert versioned.status_code == 200
    assert versioned.headers["content-encoding"] == "gzip"
    assert "immutable" in versioned.headers["cache-control"]
    assert versioned.content == (STATIC_DIR / "css" / "app.css").read_bytes()
    # Asked for without its version, a file is checked with the server before each use.
    unversioned = client.get("/static/css/app.css", headers=GZIP)
    assert unversioned.headers["cache-control"] == "no-cache"
    assert client.get("/static/nothing-here.js").status_code == 404


def test_swagger_ui_is_gzipped_and_versioned(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    response = make_client(sqlite_url).get(f"{SWAGGER_URL}/swagger-ui-bundle.js", headers=GZIP)
    assert response.status_code == 200
    assert response.headers["content-encoding"] == "gzip"
    assert "immutable" in response.headers["cache-control"]
