"""The API documentation works offline, within the Content-Security-Policy."""

from __future__ import annotations

from tests.browser.conftest import screenshot


def test_the_api_docs_list_the_operations(page) -> None:
    requested: list[str] = []
    page.on("request", lambda request: requested.append(request.url))
    page.goto("/api/v1/docs")
    page.locator(".opblock").first.wait_for(timeout=30_000)
    assert page.locator(".opblock").count() > 20
    assert page.get_by_text("/api/v1/patients", exact=True).first.is_visible()
    assert page.get_by_text("chamberlab clinical records").first.is_visible()
    screenshot(page, "api-docs")
    # Nothing came from anywhere but the server itself (the page fixture fails the test on
    # a console error, which is what a refused script or style would give).
    base = page.url.split("/api/")[0]
    assert requested and all(url.startswith((base, "data:")) for url in requested)
