"""A real chamberlab server on loopback and Debian's Chromium driven by Playwright.

The server is ``chamberlab serve`` in its embedded mode (SQLite, analyses
in-process, the demo clinic seeded) in a scratch directory, so the browser
sees exactly what a newcomer's ``make run`` serves. Every page a test opens is
watched: a console error or a blocked resource (e.g. by the CSP) fails it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import pytest

from app.demo.seed import DEMO_SEEDED_MARKER, DEMO_USERS
from tests.support.services import free_port, require

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "screenshots"
# Chromium as root in a sandboxed machine with a closed network: no sandbox, no GPU,
# and none of the background connections that the network would refuse.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
DEMO_PASSWORDS = {demo.role.value: (demo.email, demo.password) for demo in DEMO_USERS}
STARTUP_TIMEOUT_S = 180  # the demo clinic is seeded first; shared machines are slow


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if "tests/browser/" in str(item.fspath):
            item.add_marker(pytest.mark.browser)


@dataclass
class LiveServer:
    base_url: str
    root: Path
    process: subprocess.Popen[bytes]
    log_path: Path

    @property
    def database_url(self) -> str:
        return f"sqlite:///{self.root / 'chamberlab.db'}"

    @property
    def data_dir(self) -> Path:
        return self.root / "data"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")


def _wait_until_up(server: LiveServer) -> None:
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while time.monotonic() < deadline:
        if server.process.poll() is not None:
            pytest.fail(f"chamberlab serve exited at start:\n{server.log()}", pytrace=False)
        try:
            answers = httpx.get(f"{server.base_url}/login", timeout=2).status_code == 200
        except httpx.HTTPError:
            answers = False
        # The demo clinic's patients are seeded in the background once the port answers.
        if answers and (server.data_dir / DEMO_SEEDED_MARKER).exists():
            return
        time.sleep(0.2)
    pytest.fail(f"chamberlab serve did not answer in {STARTUP_TIMEOUT_S} s", pytrace=False)


@pytest.fixture(scope="session")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    root = tmp_path_factory.mktemp("live-server")
    port = free_port()
    environment = {
        **{k: v for k, v in os.environ.items() if not k.startswith("CHAMBERLAB_")},
        "CHAMBERLAB_DATABASE_URL": f"sqlite:///{root / 'chamberlab.db'}",
        "CHAMBERLAB_DATA_DIR": str(root / "data"),
    }
    log_path = root / "server.log"
    with log_path.open("wb") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port)],
            cwd=root,
            env=environment,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    server = LiveServer(f"http://127.0.0.1:{port}", root, process, log_path)
    try:
        _wait_until_up(server)
        yield server
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    reason = (
        None if CHROMIUM.exists() else f"{CHROMIUM} is not installed (apt-get install chromium)"
    )
    require(reason, "Chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(
            executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS
        )
        yield launched
        launched.close()


@dataclass
class PageProblems:
    """What went wrong in the page while a test drove it."""

    messages: list[str] = field(default_factory=list)


def _console(problems: PageProblems, message) -> None:
    # A page's own 4xx status (e.g. a refused log-in) is logged as "Failed to load resource";
    # failed sub-resources are caught from their responses instead (``_subresource``).
    if message.type == "error" and not message.text.startswith("Failed to load resource"):
        problems.messages.append(f"console error: {message.text}")


def _failed_request(problems: PageProblems, request) -> None:
    # A request the browser itself abandoned (the page moved on, e.g. the favicon of a page
    # left at once, or a navigation that became a download) is not a fault of the page.
    if "ERR_ABORTED" not in (request.failure or ""):
        problems.messages.append(f"request failed: {request.url} ({request.failure})")


def _subresource(problems: PageProblems, response) -> None:
    request = response.request
    if response.status >= 400 and request.resource_type not in {"document", "fetch", "xhr"}:
        problems.messages.append(
            f"{request.resource_type} {request.url} answered {response.status}"
        )


@pytest.fixture
def page(browser, live_server: LiveServer) -> Iterator[object]:
    context = browser.new_context(
        base_url=live_server.base_url, viewport={"width": 1280, "height": 900}
    )
    opened = context.new_page()
    problems = PageProblems()
    opened.on("console", lambda message: _console(problems, message))
    opened.on("pageerror", lambda error: problems.messages.append(f"page error: {error}"))
    opened.on("response", lambda response: _subresource(problems, response))
    opened.on("requestfailed", lambda request: _failed_request(problems, request))
    opened.problems = problems
    yield opened
    context.close()
    expected = getattr(opened, "expected_problems", ())
    unexpected = [m for m in problems.messages if not any(e in m for e in expected)]
    assert not unexpected, "the page reported errors:\n" + "\n".join(unexpected)


def log_in(page, role: str) -> None:
    """Log in through the form as the demo clinic's user of ``role``."""
    email, password = DEMO_PASSWORDS[role]
    page.goto("/login")
    page.get_by_label("E-mail").fill(email)
    page.get_by_label("Password").fill(password)
    page.get_by_role("button", name="Log in").click()
    page.wait_for_url("**/patients**")


def screenshot(page, name: str) -> Path:
    """A full-page screenshot under test-artifacts/screenshots (ignored by git)."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path
