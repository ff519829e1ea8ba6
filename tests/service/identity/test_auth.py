"""Log-in, session tokens, expiry and log-out (throttling: test_login_throttle.py)."""

from __future__ import annotations

from collections.abc import Callable
from datetime import timedelta

from fastapi.testclient import TestClient
from sqlalchemy import select, update

from app.audit.models import AuditEvent
from app.core.db import session_factory, utcnow
from app.core.security import token_digest
from app.identity.deps import SESSION_COOKIE
from app.identity.models import UserSession
from app.identity.roles import Role
from tests.service.accounts import TEST_PASSWORD, add_user
from tests.support.keys import TEST_SECRET_KEY

LOGIN = "/api/v1/auth/login"
ME = "/api/v1/auth/me"


def login(client: TestClient, email: str, password: str = TEST_PASSWORD):
    return client.post(LOGIN, json={"email": email, "password": password})


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def digest(token: str) -> str:
    """The stored form of a token under the test apps' secret key."""
    return token_digest(token, TEST_SECRET_KEY)


def audit_actions(database_url: str, user_id: int) -> list[str]:
    with session_factory(database_url)() as session:
        query = select(AuditEvent.action).where(AuditEvent.actor_id == user_id)
        return list(session.scalars(query.order_by(AuditEvent.id)))


def test_login_answers_a_bearer_token_and_sets_an_http_only_cookie(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.THERAPIST,))
    client = make_client(postgres_url)
    response = login(client, user.email.upper())  # e-mail matching ignores case
    assert response.status_code == 200
    body = response.json()
    assert body["token_type"] == "bearer"
    assert body["user"]["email"] == user.email
    assert body["user"]["roles"] == ["therapist"]
    assert body["user"]["last_login_at"] is not None
    cookie = response.headers["set-cookie"]
    assert cookie.startswith(f"{SESSION_COOKIE}={body['token']};")
    assert "HttpOnly" in cookie
    assert "SameSite=lax" in cookie
    assert "Secure" not in cookie  # embedded mode serves plain http on loopback
    # The cookie alone authenticates a browser; the token alone authenticates a script.
    assert client.get(ME).json()["id"] == user.id
    assert make_client(postgres_url).get(ME, headers=bearer(body["token"])).json()["id"] == user.id


def test_cookie_is_secure_outside_the_embedded_mode(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.CLINICIAN,))
    client = make_client(postgres_url, env="development")
    assert "Secure" in login(client, user.email).headers["set-cookie"]


def test_only_the_token_digest_is_stored_and_each_login_gets_a_new_token(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.CLINICIAN,))
    client = make_client(postgres_url)
    tokens = [login(client, user.email).json()["token"] for _ in range(2)]
    assert tokens[0] != tokens[1]
    with session_factory(postgres_url)() as session:
        stored = set(
            session.scalars(select(UserSession.token_hash).where(UserSession.user_id == user.id))
        )
    assert stored == {digest(token) for token in tokens}
    assert all(len(value) == 64 for value in stored)
    assert not stored & set(tokens)


def test_a_new_secret_key_ends_every_session(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.CLINICIAN,))
    token = login(make_client(postgres_url), user.email).json()["token"]
    rotated = make_client(postgres_url, secret_key="a freshly generated secret key " * 2)
    assert rotated.get(ME, headers=bearer(token)).status_code == 401


def test_wrong_password_and_unknown_email_are_refused_alike_and_audited(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.CLINICIAN,))
    client = make_client(postgres_url)
    wrong = login(client, user.email, "not the password")
    unknown = login(client, "nobody-" + user.email)
    assert wrong.status_code == unknown.status_code == 401
    assert wrong.json()["detail"] == unknown.json()["detail"]
    assert SESSION_COOKIE not in wrong.headers.get("set-cookie", "")
    assert audit_actions(postgres_url, user.id)[-1] == "login_failed"
    with session_factory(postgres_url)() as session:
        anonymous = session.scalars(
            select(AuditEvent.detail).where(
                AuditEvent.action == "login_failed", AuditEvent.actor_id.is_(None)
            )
        ).all()
    assert any(f"nobody-{user.email}" in (detail or "") for detail in anonymous)


def test_logout_revokes_the_session(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.ADMIN,))
    client = make_client(postgres_url)
    answer = login(client, user.email).json()
    token = answer["token"]
    # Relying on the cookie alone, a bodiless POST could be forged by another site: refused.
    forged = client.post("/api/v1/auth/logout")
    assert forged.status_code == 403
    assert forged.json()["code"] == "csrf_failed"
    response = client.post("/api/v1/auth/logout", headers={"X-CSRF-Token": answer["csrf_token"]})
    assert response.status_code == 204
    assert 'chamberlab_session=""' in response.headers["set-cookie"]
    stranger = make_client(postgres_url)
    assert stranger.get(ME, headers=bearer(token)).status_code == 401
    assert audit_actions(postgres_url, user.id)[-2:] == ["login", "logout"]


def age_session(database_url: str, token: str, **values: object) -> None:
    with session_factory(database_url)() as session:
        session.execute(
            update(UserSession).where(UserSession.token_hash == digest(token)).values(values)
        )
        session.commit()


def test_idle_and_absolute_expiry_end_a_session(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.CLINICIAN,))
    client = make_client(postgres_url, session_idle_minutes=30)
    idle, old, fresh = (login(client, user.email).json()["token"] for _ in range(3))
    age_session(postgres_url, idle, last_seen_at=utcnow() - timedelta(minutes=31))
    age_session(postgres_url, old, expires_at=utcnow() - timedelta(seconds=1))
    api = make_client(postgres_url, session_idle_minutes=30)
    assert api.get(ME, headers=bearer(idle)).status_code == 401
    assert api.get(ME, headers=bearer(old)).status_code == 401
    assert api.get(ME, headers=bearer(fresh)).status_code == 200


def test_use_keeps_an_idle_session_alive(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    user = add_user(postgres_url, (Role.CLINICIAN,))
    client = make_client(postgres_url)
    token = login(client, user.email).json()["token"]
    seen = utcnow() - timedelta(minutes=20)
    age_session(postgres_url, token, last_seen_at=seen)
    assert make_client(postgres_url).get(ME, headers=bearer(token)).status_code == 200
    with session_factory(postgres_url)() as session:
        row = session.scalars(
            select(UserSession).where(UserSession.token_hash == digest(token))
        ).one()
    assert row.last_seen_at > seen + timedelta(minutes=19)


def test_garbage_and_missing_credentials_are_401(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    client = make_client(postgres_url)
    assert client.get(ME).status_code == 401
    assert client.get(ME, headers=bearer("not-a-token")).status_code == 401
    assert client.get(ME, headers={"Authorization": "Basic abc"}).status_code == 401
    client.cookies.set(SESSION_COOKIE, "forged")
    response = client.get(ME)
    assert response.status_code == 401
    assert response.headers["www-authenticate"] == "Bearer"


def test_deactivating_a_user_ends_their_sessions(
    postgres_url: str, make_client: Callable[..., TestClient]
) -> None:
    admin = add_user(postgres_url, (Role.ADMIN,))
    user = add_user(postgres_url, (Role.CLINICIAN,))
    admin_client = make_client(postgres_url)
    login(admin_client, admin.email)
    token = login(make_client(postgres_url), user.email).json()["token"]
    response = admin_client.patch(f"/api/v1/users/{user.id}", json={"is_active": False})
    assert response.status_code == 200
    assert response.json()["is_active"] is False
    assert make_client(postgres_url).get(ME, headers=bearer(token)).status_code == 401
    assert login(make_client(postgres_url), user.email).status_code == 401
