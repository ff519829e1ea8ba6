"""Every API route × every role, including no login at all: denied unless granted.

The routes come from the app itself, so a route added without an entry here
fails ``test_matrix_lists_every_route``, and one added without a role check
fails the unauthenticated case.
"""

from __future__ import annotations

import re

import pytest
from fastapi.routing import APIRoute, RouteContext, iter_route_contexts
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.identity.deps import any_session, current_session
from app.identity.roles import Role
from app.main import API_PREFIX, create_app
from tests.service.accounts import ROLE_SETS, Account, log_in
from tests.service.records import new_patient, new_visit

PUBLIC = frozenset()  # no login needed
ANYONE = frozenset(Role)  # any logged-in user
STAFF = frozenset(Role)
CLINICAL = frozenset({Role.CLINICIAN, Role.THERAPIST})
CLINICIAN = frozenset({Role.CLINICIAN})
ADMIN = frozenset({Role.ADMIN})

# (method, path) -> the roles any one of which grants access.
ACCESS: dict[tuple[str, str], frozenset[Role]] = {
    ("POST", "/auth/login"): PUBLIC,
    ("POST", "/auth/logout"): ANYONE,
    ("GET", "/auth/me"): ANYONE,
    ("POST", "/auth/password"): ANYONE,
    ("GET", "/users/role-proposals"): CLINICIAN,
    ("POST", "/users/{user_id}/role-proposals/confirm"): CLINICIAN,
    ("POST", "/users/{user_id}/role-proposals/decline"): CLINICIAN,
    ("GET", "/users"): ADMIN,
    ("POST", "/users"): ADMIN,
    ("GET", "/users/{user_id}"): ADMIN,
    ("PATCH", "/users/{user_id}"): ADMIN,
    ("GET", "/audit-events"): ADMIN,
    ("POST", "/patients"): CLINICIAN,
    ("GET", "/patients"): STAFF,
    ("GET", "/patients/{patient_id}"): STAFF,
    ("PATCH", "/patients/{patient_id}"): CLINICIAN,
    ("DELETE", "/patients/{patient_id}"): ADMIN,
    ("POST", "/patients/{patient_id}/visits"): CLINICAL,
    ("GET", "/patients/{patient_id}/visits"): STAFF,
    ("GET", "/visits/{visit_id}"): STAFF,
    ("PATCH", "/visits/{visit_id}"): CLINICAL,
    ("DELETE", "/visits/{visit_id}"): ADMIN,
    ("POST", "/patients/{patient_id}/plans"): CLINICAL,
    ("GET", "/patients/{patient_id}/plans"): STAFF,
    ("GET", "/plans/{plan_id}"): STAFF,
    ("POST", "/visits/{visit_id}/recordings"): CLINICIAN,
    ("GET", "/recordings/{recording_id}"): CLINICAL,
    ("GET", "/recordings/{recording_id}/raw"): CLINICAL,
    ("POST", "/recordings/{recording_id}/reanalyse"): CLINICIAN,
    ("PUT", "/recordings/{recording_id}/reported"): CLINICIAN,
    ("GET", "/visits/{visit_id}/recordings"): CLINICAL,
    ("PATCH", "/recordings/{recording_id}"): CLINICIAN,
    ("DELETE", "/recordings/{recording_id}"): ADMIN,
    ("GET", "/analysis-runs/{run_id}"): CLINICAL,
    ("POST", "/analysis-runs/{run_id}/simulations"): CLINICIAN,
    ("GET", "/analysis-runs/{run_id}/simulations"): CLINICAL,
    ("GET", "/simulation-runs/{simulation_id}"): CLINICAL,
    ("GET", "/patients/{patient_id}/trend"): CLINICAL,
    ("GET", "/exports/cohort.csv"): ADMIN,
    ("GET", "/exports/data-dictionary.csv"): ADMIN,
    ("GET", "/exports/redcap.csv"): ADMIN,
    ("GET", "/exports/redcap-data-dictionary.csv"): ADMIN,
    ("GET", "/recordings/{recording_id}/report.pdf"): CLINICAL,
    ("GET", "/recordings/{recording_id}/fhir"): CLINICAL,
    ("GET", "/patients/{patient_id}/fhir"): CLINICAL,
}

BEFORE_PASSWORD_CHANGE = {
    ("POST", "/auth/logout"),
    ("GET", "/auth/me"),
    ("POST", "/auth/password"),
}

ABSENT_ID = 2_147_483_000  # a valid id that no row has: a granted caller gets 404, not 403


def api_routes() -> list[RouteContext]:
    """The app's API operations, as mounted (with their full paths)."""
    app = create_app(Settings(database_url="sqlite://", seed_demo=False))
    return [
        ctx
        for ctx in iter_route_contexts(app.routes)
        if isinstance(ctx.original_route, APIRoute) and ctx.path.startswith(API_PREFIX)
    ]


def app_operations() -> set[tuple[str, str]]:
    return {
        (method, route.path.removeprefix(API_PREFIX))
        for route in api_routes()
        for method in route.methods - {"HEAD"}
    }


OPERATIONS = sorted(app_operations())
CALLERS = [None, *ROLE_SETS]


def test_matrix_lists_every_route() -> None:
    assert app_operations() == set(ACCESS)


def test_every_non_public_route_resolves_the_session() -> None:
    def calls(dependant) -> set:
        return {dependant.call} | {c for d in dependant.dependencies for c in calls(d)}

    for route in api_routes():
        path = route.path.removeprefix(API_PREFIX)
        for method in route.methods - {"HEAD"}:
            if ACCESS[(method, path)] is PUBLIC:
                continue
            # What a temporary password still allows: its change, and who am I, and log-out.
            check = any_session if (method, path) in BEFORE_PASSWORD_CHANGE else current_session
            assert check in calls(route.original_route.dependant), f"{method} {path}"


def fill_path(path: str, ids: dict[str, int]) -> str:
    return re.sub(r"\{(\w+)\}", lambda m: str(ids.get(m.group(1), ABSENT_ID)), path)


@pytest.fixture
def path_ids(postgres_url: str, accounts: dict[str, Account]) -> dict[str, int]:
    """Fresh rows for the path parameters, so that a granted DELETE removes only its own."""
    author = accounts["clinician"].user
    patient = new_patient(postgres_url, author)
    visit = new_visit(postgres_url, patient, author)
    return {"patient_id": patient.id, "visit_id": visit.id, "user_id": author.id}


def caller_headers(
    caller: str | None, accounts: dict[str, Account], client: TestClient, method: str, path: str
) -> dict[str, str]:
    if caller is None:
        return {}
    if (method, path) == ("POST", "/auth/logout"):
        # Logging out ends the token; use a fresh one so the shared account keeps working.
        return {"Authorization": f"Bearer {log_in(client, accounts[caller].user.email)}"}
    return accounts[caller].headers


@pytest.mark.parametrize("caller", CALLERS, ids=lambda c: c or "anonymous")
@pytest.mark.parametrize(("method", "path"), OPERATIONS, ids=lambda v: v)
def test_access(
    method: str,
    path: str,
    caller: str | None,
    pg_client: TestClient,
    accounts: dict[str, Account],
    path_ids: dict[str, int],
) -> None:
    allowed = ACCESS[(method, path)]
    headers = caller_headers(caller, accounts, pg_client, method, path)
    body = {"json": {}} if method in {"POST", "PATCH"} else {}
    # A client of its own, so that no cookie from another login stands in for the token.
    client = TestClient(pg_client.app)
    response = client.request(
        method, API_PREFIX + fill_path(path, path_ids), headers=headers, **body
    )
    status = response.status_code
    assert status < 500, response.text
    if allowed is PUBLIC:
        assert status not in {401, 403}, response.text
    elif caller is None:
        assert status == 401, response.text
    elif set(ROLE_SETS[caller]) & allowed:
        assert status not in {401, 403}, response.text
    else:
        assert status == 403, response.text
