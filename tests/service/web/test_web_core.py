"""The page core: security headers, CSRF, friendly errors, login redirects, static assets."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pytest
from fastapi.routing import APIRoute, iter_route_contexts
from fastapi.testclient import TestClient
from sqlalchemy.exc import TimeoutError as PoolTimeout

from app.identity.roles import Role
from app.web.paths import PLOTLY_URL, STATIC_DIR, TEMPLATE_DIR
from tests.service.accounts import TEST_PASSWORD, add_user, log_in

CSRF_FIELD = re.compile(r'name="csrf_token" value="([0-9a-f]{64})"')
ABSENT_ID = "2147483000"
PUBLIC_PAGES = {"/", "/login"}


def form_token(client: TestClient, path: str = "/login") -> str:
    match = CSRF_FIELD.search(client.get(path).text)
    assert match, f"{path} carries no CSRF field"
    return match.group(1)


def page_login(
    client: TestClient,
    email: str,
    password: str = TEST_PASSWORD,
    cookies: dict[str, str] | None = None,
    **extra: str,
):
    data = {"email": email, "password": password, "csrf_token": form_token(client), **extra}
    return client.post("/login", data=data, cookies=cookies, follow_redirects=False)


def test_every_answer_carries_the_security_headers(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    client = make_client(sqlite_url)
    for path in ("/login", "/api/v1/auth/me", "/static/css/app.css", "/no-such-page"):
        headers = client.get(path).headers
        csp = headers["content-security-policy"]
        script_src = next(part for part in csp.split("; ") if part.startswith("script-src"))
        assert script_src == "script-src 'self'", path
        assert "frame-ancestors 'none'" in csp
        assert headers["x-content-type-options"] == "nosniff"
        assert headers["x-frame-options"] == "DENY"
    assert client.get("/login").headers["cache-control"] == "no-store"


def test_templates_hold_no_inline_script_and_load_nothing_from_elsewhere() -> None:
    """The CSP would block inline code anyway; this finds it before a browser does."""
    files = [*TEMPLATE_DIR.rglob("*.html"), *STATIC_DIR.rglob("*.js"), *STATIC_DIR.rglob("*.css")]
    assert files
    for path in files:
        text = path.read_text()
        if path.suffix == ".html":
            for tag in re.findall(r"<script\b[^>]*>", text):
                assert "src=" in tag or 'type="application/json"' in tag, f"{path}: {tag}"
            assert not re.search(r"\son[a-z]+\s*=", text), f"{path} has an inline event handler"
        assert not re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", text), f"{path} loads remotely"
        assert "url(http" not in text and "@import" not in text, path


def test_plotly_js_is_served_from_the_installed_wheel(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    response = make_client(sqlite_url).get(PLOTLY_URL)
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/javascript")
    assert "immutable" in response.headers["cache-control"]
    assert len(response.content) > 1_000_000  # the whole bundle, not a loader


def test_login_form_without_or_with_a_forged_token_is_refused(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    client = make_client(sqlite_url)
    form_token(client)  # the nonce cookie exists, but the form below does not carry the token
    missing = client.post("/login", data={"email": user.email, "password": TEST_PASSWORD})
    assert missing.status_code == 403
    assert "reload the page" in missing.text
    forged = client.post(
        "/login", data={"email": user.email, "password": TEST_PASSWORD, "csrf_token": "0" * 64}
    )
    assert forged.status_code == 403
    assert "chamberlab_session" not in client.cookies


def test_login_starts_a_new_session_and_the_log_in_forms_token_is_no_sessions(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.THERAPIST,))
    client = make_client(sqlite_url)
    before = form_token(client)
    answer = page_login(
        client, user.email, next="/patients", cookies={"chamberlab_session": "planted"}
    )
    assert answer.status_code == 303
    assert answer.headers["location"] == "/patients"
    assert answer.cookies.get("chamberlab_session") not in (None, "planted")
    # The token of the log-in form (bound to the pre-session nonce) validates no other form.
    stale = client.post("/logout", data={"csrf_token": before}, follow_redirects=False)
    assert stale.status_code == 403


@pytest.mark.parametrize("target", ["//evil.example/", "https://evil.example/", "/\\evil"])
def test_login_never_redirects_off_site(
    target: str, sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    answer = page_login(make_client(sqlite_url), user.email, next=target)
    assert answer.status_code == 303
    assert answer.headers["location"] == "/patients"


def test_wrong_password_rerenders_the_form_with_a_message(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    answer = page_login(make_client(sqlite_url), user.email, password="wrong")
    assert answer.status_code == 401
    assert "wrong e-mail or password" in answer.text
    assert f'value="{user.email}"' in answer.text


def test_pages_need_a_login_and_refuse_anonymous_posts(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    """Every page route, found from the app itself: anonymous GETs go to the log-in form,
    anonymous POSTs are refused; so a page added without a user dependency fails here."""
    client = make_client(sqlite_url)
    routes = [
        context
        for context in iter_route_contexts(client.app.routes)
        if isinstance(context.original_route, APIRoute)
        and not context.path.startswith(("/api/", "/static/"))
        and context.path not in PUBLIC_PAGES
    ]
    assert any(context.path == "/logout" for context in routes)
    for context in routes:
        path = re.sub(r"\{[^}]+\}", ABSENT_ID, context.path)
        for method in context.original_route.methods - {"HEAD"}:
            answer = client.request(method, path, follow_redirects=False)
            if method == "GET":
                assert answer.status_code == 303, (method, context.path, answer.status_code)
                assert answer.headers["location"].startswith("/login?next=")
            else:
                assert answer.status_code in {401, 403}, (method, context.path, answer.status_code)
                assert "text/html" in answer.headers["content-type"]


def test_error_pages_are_friendly_html_and_the_api_keeps_json(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    client = TestClient(make_client(sqlite_url).app, raise_server_exceptions=False)
    log_in(client, user.email)

    def boom() -> None:
        raise RuntimeError("secret internal detail")

    client.app.add_api_route("/boom", boom, include_in_schema=False)
    page = client.get("/no-such-page")
    assert page.status_code == 404
    assert "Page not found" in page.text
    assert user.name in page.text  # the header still shows who is signed in
    crash = client.get("/boom")
    assert crash.status_code == 500
    assert "Something went wrong" in crash.text
    assert "secret internal detail" not in crash.text and "Traceback" not in crash.text
    api = client.get("/api/v1/no-such-thing")
    assert api.status_code == 404
    assert api.json()["code"] == "not_found"


def test_static_files_exist_for_every_reference_in_the_base_template() -> None:
    base = (TEMPLATE_DIR / "base.html").read_text()
    for reference in re.findall(r'(?:src|href)="/static/([^"]+)"', base):
        assert (STATIC_DIR / reference).is_file(), reference
    assert Path(STATIC_DIR / "js" / "app.js").read_text().startswith("//")


def test_every_page_form_refuses_a_post_without_the_csrf_token(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    """Logged in with every role, each page POST found in the app is refused without the token
    (before it looks anything up), and the refusal is a page, not a traceback."""
    user = add_user(sqlite_url, (Role.CLINICIAN, Role.THERAPIST, Role.ADMIN))
    client = make_client(sqlite_url)
    assert page_login(client, user.email).status_code == 303
    posts = [
        context
        for context in iter_route_contexts(client.app.routes)
        if isinstance(context.original_route, APIRoute)
        and "POST" in context.original_route.methods
        and not context.path.startswith("/api/")
    ]
    assert any(context.path == "/logout" for context in posts)
    for context in posts:
        path = re.sub(r"\{[^}]+\}", ABSENT_ID, context.path)
        for body in ({"data": {"anything": "1"}}, {"files": {"file": ("a.csv", b"t,c\n")}}):
            answer = client.post(path, follow_redirects=False, **body)
            assert answer.status_code == 403, (context.path, answer.status_code)
            assert "did not come from chamberlab" in answer.text, context.path


@pytest.mark.parametrize(
    ("env", "prefix"), [("embedded", ""), ("development", "__Host-"), ("production", "__Host-")]
)
def test_cookies_are_httponly_lax_and_host_prefixed_outside_the_embedded_mode(
    env: str, prefix: str, sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(sqlite_url, (Role.CLINICIAN,))
    overrides = {"secret_key": "a production secret of enough length " * 2}
    client = make_client(sqlite_url, env=env, **(overrides if env == "production" else {}))
    client.base_url = client.base_url.copy_with(scheme="https")  # Secure cookies come back
    token = form_token(client)
    pre_session = client.cookies.get(f"{prefix}chamberlab_csrf")
    assert pre_session, "the log-in form sets its pre-session cookie"
    data = {"email": user.email, "password": TEST_PASSWORD, "csrf_token": token}
    answer = client.post("/login", data=data, follow_redirects=False)
    assert answer.status_code == 303
    cookies = {
        header.split("=", 1)[0]: header.lower() for header in answer.headers.get_list("set-cookie")
    }
    session = cookies[f"{prefix}chamberlab_session"]
    assert "httponly" in session and "samesite=lax" in session and "path=/" in session
    assert "domain=" not in session
    assert ("; secure" in session) is bool(prefix)
    # A __Host- cookie is refused by browsers unless Secure, Path=/ and without Domain.
    assert set(client.cookies.keys()) == {f"{prefix}chamberlab_session", f"{prefix}chamberlab_csrf"}
    page = client.get("/patients")
    assert page.status_code == 200, "the prefixed cookie is the one the server reads"


def test_no_free_database_connection_is_answered_try_again(
    sqlite_url: str, make_client: Callable[..., TestClient]
) -> None:
    """The pool's timeout (every connection busy) is a 503 with Retry-After, not a 500."""
    client = make_client(sqlite_url)

    def exhausted() -> None:
        raise PoolTimeout("QueuePool limit of size 5 overflow 10 reached")

    client.app.add_api_route("/api/v1/probe-busy", exhausted)
    client.app.add_api_route("/probe-busy", exhausted)
    api = client.get("/api/v1/probe-busy")
    assert api.status_code == 503
    assert api.json()["code"] == "server_busy"
    assert api.headers["retry-after"] == "5"
    page = client.get("/probe-busy")
    assert page.status_code == 503
    assert "too busy" in page.text and "QueuePool" not in page.text
