"""Request bodies on a real server: refused before they are read when anonymous (401) or
declared over their route's limit (413), cut off when they trickle in (408), and JSON
bodies on other routes limited to ``json_max_bytes``."""

from __future__ import annotations

import socket
from collections.abc import Iterator

import httpx
import pytest

from app.demo.seed import DEMO_USERS
from app.main import API_PREFIX
from tests.service.clinic import Clinic
from tests.service.recordings.test_file_check_lifetime import start_server, wait_until_up

BODY_TIMEOUT_S = 2
ANSWER_TIMEOUT_S = 15.0
FIFTY_MB = 50 * 1024 * 1024
DEMO_CLINICIAN = {"email": DEMO_USERS[0].email, "password": DEMO_USERS[0].password}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, int, str]]:
    root = tmp_path_factory.mktemp("body-limits")
    process, base_url = start_server(
        root, CHAMBERLAB_SEED_DEMO="true", CHAMBERLAB_BODY_READ_TIMEOUT_S=str(BODY_TIMEOUT_S)
    )
    try:
        wait_until_up(process, base_url, root / "server.log")
        login = httpx.post(f"{base_url}{API_PREFIX}/auth/login", json=DEMO_CLINICIAN, timeout=30)
        assert login.status_code == 200, login.text
        yield "127.0.0.1", int(base_url.rsplit(":", 1)[1]), login.json()["token"]
    finally:
        process.terminate()
        process.wait(timeout=30)


def send_head(address: tuple[str, int], head: str, body: bytes = b"") -> bytes:
    """Send a request's head (and the start of its body, no more); the answer's first bytes."""
    with socket.create_connection(address, timeout=ANSWER_TIMEOUT_S) as conn:
        conn.sendall(head.encode() + b"\r\n" + body)
        try:
            return conn.recv(4096)
        except TimeoutError:
            return b"(no answer)"


def head(path: str, length: int, token: str | None = None, kind: str = "application/json") -> str:
    auth = f"Authorization: Bearer {token}\r\n" if token else ""
    return (
        f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Type: {kind}\r\n"
        f"Content-Length: {length}\r\n{auth}"
    )


def test_an_anonymous_50_mb_body_gets_401_before_it_is_sent(server):
    host, port, _ = server
    kind = "multipart/form-data; boundary=x"
    answer = send_head((host, port), head(f"{API_PREFIX}/visits/1/recordings", FIFTY_MB, kind=kind))
    assert answer.startswith(b"HTTP/1.1 401"), answer


def test_a_body_declared_over_the_upload_limit_gets_413_before_it_is_sent(server):
    host, port, token = server
    kind = "multipart/form-data; boundary=x"
    path = f"{API_PREFIX}/visits/1/recordings"
    answer = send_head((host, port), head(path, FIFTY_MB + 1, token, kind=kind))
    assert answer.startswith(b"HTTP/1.1 413"), answer


def test_a_json_body_over_a_megabyte_gets_413_before_it_is_sent(server):
    host, port, token = server
    answer = send_head((host, port), head(f"{API_PREFIX}/patients", 2 * 1024 * 1024, token))
    assert answer.startswith(b"HTTP/1.1 413"), answer


def test_a_trickling_body_gets_408(server):
    host, port, token = server
    answer = send_head((host, port), head(f"{API_PREFIX}/patients", 100, token), b'{"study')
    assert answer.startswith(b"HTTP/1.1 408"), answer
    assert b"did not arrive within" in answer or b"408" in answer


def test_a_json_body_within_the_limit_is_read(sqlite_clinic: Clinic):
    answer = sqlite_clinic.client.post(
        f"{API_PREFIX}/patients", json={"study_code": "x" * 10}, headers=sqlite_clinic.headers()
    )
    assert answer.status_code != 413, answer.text


def test_a_streamed_json_body_over_the_limit_gets_413(sqlite_clinic: Clinic):
    def chunks() -> Iterator[bytes]:
        for _ in range(40):
            yield b" " * 65536

    answer = sqlite_clinic.client.post(
        f"{API_PREFIX}/patients", content=chunks(), headers=sqlite_clinic.headers()
    )
    assert answer.status_code == 413, answer.text
