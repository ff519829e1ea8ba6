"""Logging in and out through the pages, in a real browser."""

from __future__ import annotations

import re
import time

from app.identity.roles import Role
from tests.browser.conftest import LiveServer, log_in, screenshot
from tests.service.accounts import TEST_PASSWORD, add_user


def test_wrong_credentials_say_so_and_keep_the_email(page) -> None:
    page.goto("/login")
    page.get_by_label("E-mail").fill("clinician@demo.chamberlab")
    page.get_by_label("Password").fill("not the password")
    page.get_by_role("button", name="Log in").click()
    page.get_by_role("alert").wait_for()
    assert "wrong e-mail or password" in page.get_by_role("alert").inner_text()
    assert page.get_by_label("E-mail").input_value() == "clinician@demo.chamberlab"
    screenshot(page, "login-wrong-password")


def test_failed_log_ins_make_the_next_one_wait_longer_and_say_how_long(
    page, live_server: LiveServer
) -> None:
    user = add_user(live_server.database_url, (Role.CLINICIAN,), label="backoff")
    page.goto("/login")

    def attempt(password: str) -> str:
        page.get_by_label("E-mail").fill(user.email)
        page.get_by_label("Password").fill(password)
        page.get_by_role("button", name="Log in").click()
        page.get_by_role("alert").wait_for()
        return page.get_by_role("alert").inner_text()

    # Each failure doubles the wait (1, 2, 4 s); each guess here waits it out first.
    for wait_s in (1, 2, 4):
        assert "wrong e-mail or password" in attempt(f"guess {wait_s}")
        if wait_s < 4:
            time.sleep(wait_s + 0.2)
    # Within the last wait even the right password is held back, with the time to wait.
    assert re.search(r"try again in [1-4] s", attempt(TEST_PASSWORD))
    assert "/login" in page.url
    screenshot(page, "login-wait")
    time.sleep(4.2)
    page.get_by_label("Password").fill(TEST_PASSWORD)
    page.get_by_role("button", name="Log in").click()
    page.wait_for_url("**/patients**")


def test_login_lands_on_the_asked_page_and_logout_ends_the_session(page) -> None:
    page.goto("/patients")
    assert "/login?next=" in page.url
    log_in(page, "clinician")
    assert page.url.endswith("/patients")
    page.get_by_role("button", name="Log out").click()
    page.wait_for_url("**/login")
    page.goto("/patients")
    assert "/login?next=" in page.url


def test_session_cookie_is_httponly_and_lax(page) -> None:
    log_in(page, "therapist")
    cookies = {cookie["name"]: cookie for cookie in page.context.cookies()}
    session = cookies["chamberlab_session"]
    assert session["httpOnly"] is True
    assert session["sameSite"] == "Lax"
    assert cookies["chamberlab_csrf"]["httpOnly"] is True
